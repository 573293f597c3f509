//! Breakup rate (4.15) and the deagglomeration history N_c(t).

use serde::Serialize;

/// dN_c/dt of (4.15): (rate_constant Re_D/tau_p)(1 - Ad_eta/Ad_eta,crit), in particles per
/// second, reported as a positive number (N_c decreases); 0 when Ad_eta >= Ad_eta,crit.
#[inline]
pub fn breakup_rate(
    rate_constant: f64,
    re_d: f64,
    tau_p: f64,
    ad_eta: f64,
    ad_eta_crit: f64,
) -> f64 {
    let f = 1.0 - ad_eta / ad_eta_crit;
    if f > 0.0 {
        rate_constant * re_d / tau_p * f
    } else {
        0.0
    }
}

/// The whole deagglomeration history of one aggregate under constant turbulence: N_c = N_0
/// until t_br, then the linear decay of figure 6 at the rate (4.15) until full fragmentation.
///
/// Full fragmentation is when N_c reaches 1 (one primary particle, no aggregate left). The
/// rate uses the aggregate's initial diameter in Re_D, as the paper's linear fit of N_c(t) does.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Fragmentation {
    /// N_0 (particles at release).
    pub n0: f64,
    /// Time to breakup t_br (s), `None` when it never breaks.
    pub t_br: Option<f64>,
    /// |dN_c/dt| after t_br (1/s).
    pub rate: f64,
}

impl Fragmentation {
    /// N_c at time t after release.
    pub fn n_c(&self, t: f64) -> f64 {
        match self.t_br {
            Some(tb) if t > tb && self.rate > 0.0 => (self.n0 - self.rate * (t - tb)).max(1.0),
            _ => self.n0,
        }
    }

    /// The time of full fragmentation t_br + (N_0 - 1)/rate, `None` if it never happens.
    pub fn full_fragmentation_time(&self) -> Option<f64> {
        match self.t_br {
            Some(tb) if self.rate > 0.0 => Some(tb + (self.n0 - 1.0) / self.rate),
            Some(tb) if self.n0 <= 1.0 => Some(tb),
            _ => None,
        }
    }

    /// N_c(t) sampled at `samples` + 1 evenly spaced times from 0 to `t_end`.
    pub fn history(&self, t_end: f64, samples: usize) -> Vec<(f64, f64)> {
        let n = samples.max(1);
        (0..=n)
            .map(|i| {
                let t = t_end * i as f64 / n as f64;
                (t, self.n_c(t))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_vanishes_at_the_critical_adhesion_number_and_is_linear_in_re_d() {
        assert_eq!(breakup_rate(28.0, 100.0, 1e-3, 1.8, 1.8), 0.0);
        assert_eq!(breakup_rate(28.0, 100.0, 1e-3, 2.5, 1.8), 0.0);
        let r1 = breakup_rate(28.0, 100.0, 1e-3, 0.9, 1.8);
        assert!((r1 - 28.0 * 100.0 / 1e-3 * 0.5).abs() < 1e-6 * r1);
        assert!((breakup_rate(28.0, 200.0, 1e-3, 0.9, 1.8) / r1 - 2.0).abs() < 1e-14);
    }

    #[test]
    fn history_runs_from_n0_to_one() {
        let f = Fragmentation {
            n0: 101.0,
            t_br: Some(2.0),
            rate: 10.0,
        };
        assert_eq!(f.n_c(1.0), 101.0);
        assert!((f.n_c(3.0) - 91.0).abs() < 1e-12);
        let tf = f.full_fragmentation_time().unwrap();
        assert!((tf - 12.0).abs() < 1e-12);
        assert_eq!(f.n_c(tf + 5.0), 1.0);
        let h = f.history(20.0, 20);
        assert_eq!(h.len(), 21);
        assert!(h.windows(2).all(|w| w[1].1 <= w[0].1));
        let never = Fragmentation { t_br: None, ..f };
        assert_eq!(never.n_c(1e9), 101.0);
        assert!(never.full_fragmentation_time().is_none());
    }
}
