//! The G-TAB mass-spring-damper (4.8) and its exact solutions (4.9)-(4.14).
//!
//! (4.8) reads y'' = a - omega_0^2 y - 2 sigma y' with
//! a = (C_F/C_b)(rho/rho_p) u_rms^2/eta^2, omega_0^2 = C_k gamma/(rho_p eta^3) and
//! sigma = 1/t_d = (C_d/2) mu_p/(rho_p eta^2) (4.10). Its equilibrium is Ad_c = a/omega_0^2 (4.11)
//! and omega^2 = omega_0^2 - sigma^2 (4.12).
//!
//! The paper gives only the under-damped solution (4.9). With its own coefficients many
//! realistic aggregates are critically or over-damped (omega^2 <= 0), so all three are
//! implemented here through one pair of basis functions, continuous across omega^2 = 0:
//! with q = omega^2, C(t) = cos(sqrt(q) t) and S(t) = sin(sqrt(q) t)/sqrt(q) for q > 0,
//! cosh/sinh for q < 0, and their common Taylor series near q t^2 = 0 (where C = 1, S = t is
//! the critically damped case). For y(0) = y_0, y'(0) = v_0 and z = y - Ad_c:
//!
//! z(t) = e^(-sigma t) [z_0 C(t) + (v_0 + sigma z_0) S(t)],
//! y'(t) = e^(-sigma t) [v_0 C(t) - (omega_0^2 z_0 + sigma v_0) S(t)].
//!
//! From rest (y_0 = v_0 = 0) this is (4.9): y = Ad_c (1 - e^(-sigma t)[C + sigma S]).
//!
//! Breakup is the first crossing y(t_br) = 1. Between two zeros of y' the motion is monotone,
//! so the crossing is bracketed on the first monotone segment whose end reaches 1 and solved by
//! a safeguarded Halley iteration to |y - 1| <= 1e-14. Under-damped from rest the first segment
//! ends at pi/omega, which is (4.13)-(4.14); critically and over-damped the approach to Ad_c is
//! monotone and breakup happens iff Ad_c > 1. Over-damped, the root of the slow mode alone is
//! closed-form; where the fast mode e^(-r2 t) is below the last bit (r2 t > 40, as for every
//! realistic aggregate with the paper's coefficients) it is the exact root and is returned
//! without iterating.
//!
//! Speed: [`Oscillator::new`] caches omega^2, Ad_c and the roots, so y(t) costs one or two
//! exponentials; the small-t series use tabulated coefficients (no divisions).

use serde::Serialize;

/// |q t^2| below which the basis functions are evaluated by their Taylor series.
const SERIES_LIMIT: f64 = 0.05;
/// r2 t beyond which expm1(-r2 t) rounds to -1: the fast over-damped mode is gone to the last bit.
const FAST_MODE_GONE: f64 = 40.0;
/// Tolerance of the crossing |y(t_br) - 1|.
const CROSSING_TOLERANCE: f64 = 1e-14;

/// How the oscillator is damped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Damping {
    /// omega^2 > 0: (4.9).
    Under,
    /// omega^2 = 0 (to 1e-12 of omega_0^2).
    Critical,
    /// omega^2 < 0.
    Over,
}

/// The oscillator (4.8) with its coefficients frozen. Built by [`Oscillator::new`], which also
/// caches the derived rates that every evaluation of y(t) needs (omega^2, Ad_c, the roots).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Oscillator {
    /// Forcing a = (C_F/C_b)(rho/rho_p) u_rms^2/eta^2 (1/s^2).
    forcing: f64,
    /// omega_0^2 = C_k gamma/(rho_p eta^3) (1/s^2).
    omega0_sq: f64,
    /// sigma = 1/t_d (4.10) (1/s).
    sigma: f64,
    /// omega^2 = omega_0^2 - sigma^2 (4.12).
    #[serde(skip)]
    omega_sq: f64,
    /// Ad_c = a/omega_0^2 (4.11).
    #[serde(skip)]
    ad_c: f64,
    /// sqrt(|omega^2|): omega under-damped, k over-damped.
    #[serde(skip)]
    root: f64,
    /// 1/sqrt(|omega^2|) (infinite when critically damped, where the series is used).
    #[serde(skip)]
    inv_root: f64,
    /// Over-damped: the slow rate r1 = sigma - k = omega_0^2/(sigma + k) (no cancellation).
    #[serde(skip)]
    r1: f64,
    /// Over-damped: the fast rate r2 = sigma + k.
    #[serde(skip)]
    r2: f64,
}

/// Coefficients 1/(2n)! of C(x) = sum (-x)^n/(2n)! and 1/(2n+1)! of S(x)/t, n = 0..6: for
/// |x| < [`SERIES_LIMIT`] the next terms are below 1e-20.
const COS_SERIES: [f64; 7] = [
    1.0,
    1.0 / 2.0,
    1.0 / 24.0,
    1.0 / 720.0,
    1.0 / 40_320.0,
    1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
];
const SIN_SERIES: [f64; 7] = [
    1.0,
    1.0 / 6.0,
    1.0 / 120.0,
    1.0 / 5040.0,
    1.0 / 362_880.0,
    1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
];
/// Terms of the small-t series of the unit response (at most).
const RESPONSE_TERMS: usize = 40;
/// 2/(n+2) and 1/((n+2)(n+1)) of its recurrence, n = 1..RESPONSE_TERMS.
const RESPONSE_A: [f64; RESPONSE_TERMS] = {
    let mut a = [0.0; RESPONSE_TERMS];
    let mut n = 1;
    while n < RESPONSE_TERMS {
        a[n] = 2.0 / (n as f64 + 2.0);
        n += 1;
    }
    a
};
const RESPONSE_B: [f64; RESPONSE_TERMS] = {
    let mut b = [0.0; RESPONSE_TERMS];
    let mut n = 1;
    while n < RESPONSE_TERMS {
        b[n] = 1.0 / ((n as f64 + 2.0) * (n as f64 + 1.0));
        n += 1;
    }
    b
};

impl Oscillator {
    /// An oscillator from its three rates. Requires finite `forcing >= 0`, `omega0_sq > 0`,
    /// `sigma >= 0` (checked by the callers that build it from validated inputs).
    pub fn new(forcing: f64, omega0_sq: f64, sigma: f64) -> Self {
        let omega_sq = omega0_sq - sigma * sigma;
        let root = omega_sq.abs().sqrt();
        let (r1, r2) = if omega_sq < 0.0 {
            let r2 = sigma + root;
            (omega0_sq / r2, r2)
        } else {
            (0.0, 0.0)
        };
        Oscillator {
            forcing,
            omega0_sq,
            sigma,
            omega_sq,
            ad_c: forcing / omega0_sq,
            root,
            inv_root: 1.0 / root,
            r1,
            r2,
        }
    }

    /// The forcing a = (C_F/C_b)(rho/rho_p) u_rms^2/eta^2 of (4.8) (1/s^2).
    #[inline]
    pub fn forcing(&self) -> f64 {
        self.forcing
    }

    /// The stiffness omega_0^2 = C_k gamma/(rho_p eta^3) of (4.8) (1/s^2).
    #[inline]
    pub fn omega0_sq(&self) -> f64 {
        self.omega0_sq
    }

    /// The damping rate sigma = 1/t_d (4.10) (1/s).
    #[inline]
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// Ad_c = a/omega_0^2 (4.11): the equilibrium distortion.
    #[inline]
    pub fn ad_c(&self) -> f64 {
        self.ad_c
    }

    /// omega^2 = omega_0^2 - 1/t_d^2 (4.12).
    #[inline]
    pub fn omega_sq(&self) -> f64 {
        self.omega_sq
    }

    /// t_d = 1/sigma (4.10) (s); infinite without damping.
    pub fn damping_time(&self) -> f64 {
        1.0 / self.sigma
    }

    /// The damping class.
    pub fn damping(&self) -> Damping {
        let q = self.omega_sq();
        if q.abs() <= 1e-12 * self.omega0_sq {
            Damping::Critical
        } else if q > 0.0 {
            Damping::Under
        } else {
            Damping::Over
        }
    }

    /// (e^(-sigma t) C(t), e^(-sigma t) S(t)).
    #[inline]
    fn basis(&self, t: f64) -> (f64, f64) {
        let s = self.sigma;
        let q = self.omega_sq;
        let x = q * t * t;
        if x.abs() < SERIES_LIMIT {
            // C = sum (-x)^n/(2n)!, S = t sum (-x)^n/(2n+1)!, by Horner in -x.
            let mx = -x;
            let mut c = COS_SERIES[6];
            let mut sn = SIN_SERIES[6];
            for n in (0..6).rev() {
                c = c * mx + COS_SERIES[n];
                sn = sn * mx + SIN_SERIES[n];
            }
            let e = (-s * t).exp();
            (e * c, e * sn * t)
        } else if q > 0.0 {
            let e = (-s * t).exp();
            let (sin, cos) = (self.root * t).sin_cos();
            (e * cos, e * sin * self.inv_root)
        } else {
            // e^(-sigma t) cosh(kt) = (e^(-r1 t) + e^(-r2 t))/2 with r1 = sigma - k computed
            // stably as omega_0^2/(sigma + k), r2 = sigma + k; no overflow for large t.
            let e1 = (-self.r1 * t).exp();
            let e2 = (-self.r2 * t).exp();
            (0.5 * (e1 + e2), 0.5 * (e1 - e2) * self.inv_root)
        }
    }

    /// Whether `t` is in the small-time region where the unit response is summed as a series.
    #[inline]
    fn small_t(&self, t: f64) -> bool {
        self.omega0_sq * t * t < 0.25 && self.sigma * t < 0.5
    }

    /// Whether `t` is in the over-damped region of the two-exponential closed form.
    #[inline]
    fn over_closed_form(&self, t: f64) -> bool {
        self.omega_sq < 0.0 && (self.omega_sq * t * t).abs() >= SERIES_LIMIT
    }

    /// Phi(t) = 1 - e^(-sigma t)(C + sigma S): the response from rest to a unit equilibrium,
    /// y = Ad_c Phi. Evaluated without cancellation, which matters when Ad_c is large and the
    /// crossing y = 1 happens at Phi = 1/Ad_c << 1.
    #[inline]
    fn unit_response(&self, t: f64) -> f64 {
        if self.small_t(t) {
            return self.unit_response_series(t);
        }
        if self.over_closed_form(t) {
            return self.over_damped_from_rest(t).0;
        }
        let (ec, es) = self.basis(t);
        1.0 - ec - self.sigma * es
    }

    /// The Taylor series of Phi from Phi'' + 2 sigma Phi' + omega_0^2 Phi = omega_0^2,
    /// Phi(0) = Phi'(0) = 0, for omega_0 t < 1/2 and sigma t < 1/2: b_n = a_n t^n,
    /// b_2 = omega_0^2 t^2/2, b_(n+2) = -(2 (sigma t)(n+1) b_(n+1) + (omega_0 t)^2 b_n)/((n+2)(n+1)).
    #[inline]
    fn unit_response_series(&self, t: f64) -> f64 {
        let st = self.sigma * t;
        let wt2 = self.omega0_sq * t * t;
        let (mut b0, mut b1) = (0.0, 0.5 * wt2);
        let mut sum = b1;
        for n in 1..RESPONSE_TERMS {
            let b2 = -(st * RESPONSE_A[n] * b1 + wt2 * RESPONSE_B[n] * b0);
            sum += b2;
            if b2.abs() <= 1e-17 * sum.abs() {
                break;
            }
            b0 = b1;
            b1 = b2;
        }
        sum
    }

    /// Over-damped, from rest: (Phi, e^(-sigma t) S) = ([r2 (1 - e1) - r1 (1 - e2)]/(r2 - r1),
    /// (e1 - e2)/(r2 - r1)) with e_i = e^(-r_i t) through expm1: no cancellation for strongly
    /// over-damped aggregates. Once r2 t > 40, expm1(-r2 t) is -1 to the last bit and is not
    /// evaluated.
    #[inline]
    fn over_damped_from_rest(&self, t: f64) -> (f64, f64) {
        let (r1, r2) = (self.r1, self.r2);
        let m1 = (-r1 * t).exp_m1();
        let m2 = if r2 * t > FAST_MODE_GONE {
            -1.0
        } else {
            (-r2 * t).exp_m1()
        };
        let inv = 0.5 * self.inv_root;
        ((r1 * m2 - r2 * m1) * inv, (m1 - m2) * inv)
    }

    /// [`Self::unit_response`] when the basis (e C, e S) at `t` is already known: reuses it
    /// instead of evaluating it again (the parcel's hot path).
    #[inline]
    fn unit_response_with_basis(&self, t: f64, ec: f64, es: f64) -> f64 {
        if self.small_t(t) || self.over_closed_form(t) {
            self.unit_response(t)
        } else {
            1.0 - ec - self.sigma * es
        }
    }

    /// (y, dy/dt) from rest, y(0) = y'(0) = 0, in one evaluation of the basis: the hot path
    /// of the breakup-time solver.
    #[inline]
    pub fn state_from_rest(&self, t: f64) -> (f64, f64) {
        if self.over_closed_form(t) {
            let (phi, es) = self.over_damped_from_rest(t);
            return (self.ad_c * phi, self.forcing * es);
        }
        let (ec, es) = self.basis(t);
        let phi = if self.small_t(t) {
            self.unit_response_series(t)
        } else {
            1.0 - ec - self.sigma * es
        };
        (self.ad_c * phi, self.forcing * es)
    }

    /// Distortion y(t) from rest, y(0) = y'(0) = 0 ((4.9) and its critically and over-damped
    /// counterparts).
    #[inline]
    pub fn y(&self, t: f64) -> f64 {
        self.ad_c * self.unit_response(t)
    }

    /// dy/dt from rest: Ad_c omega_0^2 e^(-sigma t) S(t) = a e^(-sigma t) S(t).
    #[inline]
    pub fn dydt(&self, t: f64) -> f64 {
        self.forcing * self.basis(t).1
    }

    /// Exact state after time `t` from (y0, v0): the free response of (y0, v0) plus the
    /// forced response from rest, y = y0 e C + (v0 + sigma y0) e S + Ad_c Phi(t).
    #[inline]
    pub fn evolve(&self, y0: f64, v0: f64, t: f64) -> (f64, f64) {
        if y0 == 0.0 && v0 == 0.0 {
            return self.state_from_rest(t);
        }
        let (ec, es) = self.basis(t);
        let y = y0 * ec
            + (v0 + self.sigma * y0) * es
            + self.ad_c() * self.unit_response_with_basis(t, ec, es);
        let v = v0 * ec - (self.omega0_sq * y0 + self.sigma * v0) * es + self.forcing * es;
        (y, v)
    }

    /// d^2y/dt^2 from (4.8).
    #[inline]
    fn acceleration(&self, y: f64, v: f64) -> f64 {
        self.forcing - self.omega0_sq * y - 2.0 * self.sigma * v
    }

    /// The supremum of y(t) from rest: Ad_c (1 + e^(-pi/(omega t_d))) under-damped (4.13),
    /// Ad_c otherwise (approached, never reached).
    pub fn max_y(&self) -> f64 {
        let q = self.omega_sq();
        if q > 0.0 {
            self.ad_c * (1.0 + (-self.sigma * std::f64::consts::PI / self.root).exp())
        } else {
            self.ad_c()
        }
    }

    /// The breakup time from rest: the first t with y(t) = 1 ((4.14), and its critically and
    /// over-damped counterparts), or `None` if y never reaches 1.
    pub fn breakup_time(&self) -> Option<f64> {
        if self.forcing.is_nan() || self.forcing <= 0.0 {
            return None;
        }
        let q = self.omega_sq();
        if q > 0.0 {
            // The first monotone segment ends at pi/omega ((4.13)-(4.14)).
            let t_end = std::f64::consts::PI / self.root;
            let y_end = self.y(t_end);
            if y_end < 1.0 {
                return None;
            }
            // Guess from the early-time parabola y = a t^2/2, inside the bracket.
            let guess = (2.0 / self.forcing).sqrt().min(t_end / y_end.max(1.0));
            return Some(self.solve(0.0, 0.0, 0.0, t_end, guess));
        }
        // Critically or over-damped: monotone approach to Ad_c, breakup iff Ad_c > 1.
        let ad_c = self.ad_c();
        if ad_c <= 1.0 {
            return None;
        }
        if q >= 0.0 {
            // Exactly critically damped: start from the early-time parabola y = a t^2/2.
            let guess = (2.0 / self.forcing).sqrt();
            return Some(self.solve(0.0, 0.0, 0.0, f64::INFINITY, guess));
        }
        // The slow mode alone: with e_i = e^(-r_i t), y = Ad_c [r2 (1 - e1) - r1 (1 - e2)]/(r2 - r1)
        // = 1 with e2 = 0 gives e1 = 1 - x, x = (r1 + (r2 - r1)/Ad_c)/r2, i.e.
        // 1 - x = (r2 - r1)(1 - 1/Ad_c)/r2 = 2 k (a - omega_0^2)/(a r2), t = -ln(1 - x)/r1.
        // The divisions are products by reciprocals that do not wait on one another.
        let (r1, r2) = (self.r1, self.r2);
        let inv_r2 = 1.0 / r2;
        let inv_r1 = r2 / self.omega0_sq;
        let x = (r1 + (r2 - r1) * (self.omega0_sq / self.forcing)) * inv_r2;
        let log_1mx = if x < 0.5 {
            (-x).ln_1p()
        } else {
            // 1 - x without cancellation (a - omega_0^2 is exact when they are close).
            (2.0 * self.root * (self.forcing - self.omega0_sq) / self.forcing * inv_r2).ln()
        };
        let guess = -log_1mx * inv_r1;
        if r2 * guess > FAST_MODE_GONE && guess.is_finite() {
            // e^(-r2 t) is below the last bit of 1 there, so the over-damped y(t) evaluates as
            // the slow mode alone and the guess is its exact root: nothing left to iterate.
            return Some(guess);
        }
        Some(self.solve(0.0, 0.0, 0.0, f64::INFINITY, guess))
    }

    /// The first time in (0, `dt`] at which y, started from (y0, v0) with y0 < 1, reaches 1.
    pub fn first_crossing(&self, y0: f64, v0: f64, dt: f64) -> Option<f64> {
        if y0 >= 1.0 {
            return Some(0.0);
        }
        if dt <= 0.0 {
            return None;
        }
        let mut ends = [dt; 3];
        let mut m = 0;
        if let Some(t1) = self.first_velocity_zero(y0, v0) {
            if t1 < dt {
                ends[m] = t1;
                m += 1;
                let q = self.omega_sq();
                if q > 0.0 {
                    let t2 = t1 + std::f64::consts::PI / self.root;
                    if t2 < dt {
                        ends[m] = t2;
                        m += 1;
                    }
                }
            }
        }
        ends[m] = dt;
        let mut a = 0.0;
        for &b in &ends[..=m] {
            let (yb, _) = self.evolve(y0, v0, b);
            if yb >= 1.0 {
                return Some(self.solve(y0, v0, a, b, 0.5 * (a + b)));
            }
            a = b;
        }
        None
    }

    /// The first t > 0 at which y'(t) = 0, from (y0, v0).
    fn first_velocity_zero(&self, y0: f64, v0: f64) -> Option<f64> {
        let z0 = y0 - self.ad_c();
        let b = self.omega0_sq * z0 + self.sigma * v0;
        if v0 == 0.0 && b == 0.0 {
            return None;
        }
        let q = self.omega_sq();
        if q > 0.0 {
            let w = self.root;
            let pi = std::f64::consts::PI;
            let mut th = (v0 * w).atan2(b).rem_euclid(pi);
            if th <= 0.0 {
                th = pi;
            }
            Some(th / w)
        } else if q < 0.0 {
            let k = self.root;
            let r = k * v0 / b;
            (r > 0.0 && r < 1.0).then(|| r.atanh() / k)
        } else {
            let t = v0 / b;
            (t > 0.0).then_some(t)
        }
    }

    /// Solves y(t) = 1 on [a, b] (b may be infinite) where y, started from (y0, v0), is
    /// monotone increasing with y(a) < 1 <= y(b), from the guess `t`: Halley's iteration (y''
    /// comes free from (4.8)), falling back to Newton and to bisection (or doubling while b is
    /// infinite) whenever a step would leave the bracket.
    fn solve(&self, y0: f64, v0: f64, mut a: f64, mut b: f64, guess: f64) -> f64 {
        let mut t = if guess > a && guess < b {
            guess
        } else if b.is_finite() {
            0.5 * (a + b)
        } else {
            2.0 * a.max(1e-300)
        };
        for _ in 0..300 {
            let (y, v) = self.evolve(y0, v0, t);
            let f = y - 1.0;
            if f.abs() <= CROSSING_TOLERANCE {
                return t;
            }
            if f < 0.0 {
                a = t;
            } else {
                b = t;
            }
            if b.is_finite() && b - a <= 4.0 * f64::EPSILON * b {
                // The bracket cannot shrink further: return the end closer to the crossing.
                let ya = self.evolve(y0, v0, a).0;
                let yb = self.evolve(y0, v0, b).0;
                return if (yb - 1.0).abs() < (1.0 - ya).abs() {
                    b
                } else {
                    a
                };
            }
            let acc = self.acceleration(y, v);
            let den = 2.0 * v * v - f * acc;
            let halley = t - 2.0 * f * v / den;
            let newton = t - f / v;
            t = if den != 0.0 && halley > a && halley < b {
                halley
            } else if v != 0.0 && newton > a && newton < b {
                newton
            } else if b.is_finite() {
                0.5 * (a + b)
            } else {
                2.0 * t
            };
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Classical RK4 integration of (4.8) with `steps` steps, the reference solution.
    fn rk4(o: &Oscillator, y0: f64, v0: f64, t: f64, steps: usize) -> (f64, f64) {
        let f = |y: f64, v: f64| (v, o.forcing - o.omega0_sq * y - 2.0 * o.sigma * v);
        let h = t / steps as f64;
        let (mut y, mut v) = (y0, v0);
        for _ in 0..steps {
            let (k1y, k1v) = f(y, v);
            let (k2y, k2v) = f(y + 0.5 * h * k1y, v + 0.5 * h * k1v);
            let (k3y, k3v) = f(y + 0.5 * h * k2y, v + 0.5 * h * k2v);
            let (k4y, k4v) = f(y + h * k3y, v + h * k3v);
            y += h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
        (y, v)
    }

    fn cases() -> Vec<(&'static str, Oscillator)> {
        vec![
            ("under", Oscillator::new(2.5, 1.0, 0.2)),
            ("critical", Oscillator::new(2.5, 1.0, 1.0)),
            ("near-critical", Oscillator::new(2.5, 1.0, 1.0 - 1e-7)),
            ("over", Oscillator::new(2.5, 1.0, 3.0)),
            ("strongly over", Oscillator::new(2.5, 1.0, 300.0)),
        ]
    }

    #[test]
    fn analytic_y_matches_numerical_integration_in_all_damping_classes() {
        for (name, o) in cases() {
            for &(y0, v0) in &[(0.0, 0.0), (0.3, -0.7), (-0.2, 1.5)] {
                for &t in &[0.01, 0.3, 1.0, 2.7, 6.0] {
                    let (y, v) = o.evolve(y0, v0, t);
                    let steps = (t * o.sigma.max(1.0) * 4000.0) as usize + 2000;
                    let (yr, vr) = rk4(&o, y0, v0, t, steps);
                    let scale = yr.abs().max(1e-3);
                    assert!(
                        ((y - yr) / scale).abs() < 1e-8,
                        "{name} y0={y0} v0={v0} t={t}: y {y} vs {yr}"
                    );
                    assert!(
                        ((v - vr) / vr.abs().max(1e-3)).abs() < 1e-8,
                        "{name} t={t}: v {v} vs {vr}"
                    );
                }
            }
        }
    }

    #[test]
    fn y_and_breakup_time_are_continuous_across_critical_damping() {
        let crit = Oscillator::new(2.5, 1.0, 1.0);
        let tc = crit.breakup_time().unwrap();
        for eps in [1e-3, 1e-6, 1e-9] {
            for s in [1.0 - eps, 1.0 + eps] {
                let o = Oscillator::new(2.5, 1.0, s);
                let t = o.breakup_time().unwrap();
                assert!((t - tc).abs() < 10.0 * eps * tc, "sigma={s}: {t} vs {tc}");
                for tt in [0.5, 1.0, 3.0, 10.0] {
                    assert!((o.y(tt) - crit.y(tt)).abs() < 10.0 * eps);
                }
            }
        }
        // The series and closed forms agree where they meet.
        let o = Oscillator::new(2.5, 1.0, 0.99);
        let t_meet = (SERIES_LIMIT / o.omega_sq()).sqrt();
        let below = o.y(t_meet * (1.0 - 1e-12));
        let above = o.y(t_meet * (1.0 + 1e-12));
        let slope = o.dydt(t_meet).abs() * 2e-12 * t_meet;
        assert!(
            (below - above).abs() < 1e-13 + 1.5 * slope,
            "{below} vs {above}"
        );
    }

    #[test]
    fn breakup_time_is_the_first_crossing() {
        for (name, o) in cases() {
            let t = o.breakup_time().expect(name);
            assert!(
                (o.y(t) - 1.0).abs() <= 1e-12,
                "{name}: y(t_br) = {}",
                o.y(t)
            );
            // No earlier crossing: y is below 1 on a fine grid before t_br.
            for i in 1..2000 {
                let ti = t * i as f64 / 2000.0;
                assert!(o.y(ti) < 1.0, "{name}: y({ti}) = {} >= 1", o.y(ti));
            }
        }
        // Under-damped: the crossing lies before pi/omega (4.14).
        let o = Oscillator::new(2.5, 1.0, 0.2);
        assert!(o.breakup_time().unwrap() < std::f64::consts::PI / o.omega_sq().sqrt());
    }

    #[test]
    fn breakup_criterion_4_13() {
        // Under-damped with Ad_c < 1 but an overshoot above 1: breaks (4.13).
        let o = Oscillator::new(0.8, 1.0, 0.1);
        assert!(o.max_y() > 1.0 && o.ad_c() < 1.0);
        assert!(o.breakup_time().is_some());
        // Over-damped with Ad_c < 1 never breaks; with Ad_c just above 1 it does, late.
        assert!(Oscillator::new(0.99, 1.0, 3.0).breakup_time().is_none());
        let late = Oscillator::new(1.0001, 1.0, 3.0).breakup_time().unwrap();
        assert!(late > 10.0);
        // A too-weak under-damped one does not.
        assert!(Oscillator::new(0.5, 1.0, 0.1).breakup_time().is_none());
        // The first maximum sits where (4.13) says.
        let o = Oscillator::new(0.8, 1.0, 0.1);
        let t1 = std::f64::consts::PI / o.omega_sq().sqrt();
        assert!((o.y(t1) - o.max_y()).abs() < 1e-12);
    }

    #[test]
    fn first_crossing_from_any_state() {
        let o = Oscillator::new(0.7, 1.0, 0.05);
        // From rest: equals breakup_time.
        let t = o.breakup_time().unwrap();
        assert!((o.first_crossing(0.0, 0.0, 100.0).unwrap() - t).abs() < 1e-12 * t);
        // Moving down first, crossing after a minimum.
        let tc = o.first_crossing(0.5, -1.0, 100.0).unwrap();
        let (y, _) = o.evolve(0.5, -1.0, tc);
        assert!((y - 1.0).abs() < 1e-12);
        for i in 1..1000 {
            assert!(o.evolve(0.5, -1.0, tc * i as f64 / 1000.0).0 < 1.0);
        }
        // Not within a short step.
        assert!(o.first_crossing(0.0, 0.0, 0.1 * t).is_none());
    }
}
