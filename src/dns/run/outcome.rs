//! The outcome of a coupled run from its N_c(t) record (sections 3.3-3.4 and 4).
//!
//! Definitions (each threshold a parameter of [`OutcomeRules`]):
//! * N_c0 is N_c at release (t = 0).
//! * First breakup: the first sample at which N_c <= N_c0 - max(`min_drop`,
//!   ceil(`breakup_fraction` N_c0)); t_br is its time (time from release to first breakup).
//! * "instantaneous" when t_br <= `instantaneous_tau_f` tau_f (reported t_br = 0, as the paper
//!   reports for Ad_eta <= 0.5); "delayed" otherwise; "none" when no sample meets the breakup
//!   condition to the end of the run (the paper requires the run to reach 1000 tau_f;
//!   [`Outcome::conclusive`] says whether it did).
//! * Breakup rate dN_c/dt: minus the slope of the least-squares line through the samples from
//!   t_br until N_c first falls to `fit_end_fraction` N_c0 (or the end of the run), in 1/s
//!   (positive for breakup); 0 for "none".

use serde::{Deserialize, Serialize};

/// Thresholds for [`analyse`]; see the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutcomeRules {
    /// Relative drop of N_c that counts as breakup (default 0.01).
    pub breakup_fraction: f64,
    /// Smallest drop of N_c in particles that counts as breakup (default 2).
    pub min_drop: usize,
    /// Breakup within this many tau_f of release is "instantaneous" (default 10).
    pub instantaneous_tau_f: f64,
    /// The linear fit of N_c(t) ends where N_c falls to this fraction of N_c0 (default 0.2).
    pub fit_end_fraction: f64,
    /// A "none" outcome is conclusive once the run reaches this many tau_f (paper: 1000).
    pub no_breakup_tau_f: f64,
}

impl Default for OutcomeRules {
    fn default() -> Self {
        OutcomeRules {
            breakup_fraction: 0.01,
            min_drop: 2,
            instantaneous_tau_f: 10.0,
            fit_end_fraction: 0.2,
            no_breakup_tau_f: 1000.0,
        }
    }
}

/// Breakup class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutcomeKind {
    /// Breakup starts within `instantaneous_tau_f` of release.
    Instantaneous,
    /// Breakup starts later.
    Delayed,
    /// N_c does not drop to the end of the run.
    None,
}

impl OutcomeKind {
    /// The name written to result.json.
    pub fn as_str(self) -> &'static str {
        match self {
            OutcomeKind::Instantaneous => "instantaneous",
            OutcomeKind::Delayed => "delayed",
            OutcomeKind::None => "none",
        }
    }
}

/// What [`analyse`] finds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// The class.
    pub kind: OutcomeKind,
    /// t_br in s as reported (0 for instantaneous, None for no breakup).
    pub t_br: Option<f64>,
    /// The measured time of first breakup (s), also for the instantaneous class.
    pub t_first_drop: Option<f64>,
    /// -dN_c/dt from the linear fit (1/s), 0 without breakup.
    pub breakup_rate: f64,
    /// Whether the run was long enough for the class to be final (always true with breakup).
    pub conclusive: bool,
    /// N_c at release.
    pub n_c0: usize,
}

/// Classifies a run from samples `(t, N_c)` with t >= 0 the time since release (s), in time order.
pub fn analyse(samples: &[(f64, usize)], tau_f: f64, rules: &OutcomeRules) -> Outcome {
    let Some(&(_, n0)) = samples.first() else {
        return Outcome {
            kind: OutcomeKind::None,
            t_br: None,
            t_first_drop: None,
            breakup_rate: 0.0,
            conclusive: false,
            n_c0: 0,
        };
    };
    let drop = rules
        .min_drop
        .max((rules.breakup_fraction * n0 as f64).ceil() as usize);
    let first = samples.iter().position(|&(_, n)| n + drop <= n0);
    let t_end = samples.last().map(|s| s.0).unwrap_or(0.0);
    let Some(i_br) = first else {
        return Outcome {
            kind: OutcomeKind::None,
            t_br: None,
            t_first_drop: None,
            breakup_rate: 0.0,
            conclusive: t_end >= rules.no_breakup_tau_f * tau_f,
            n_c0: n0,
        };
    };
    let t_first = samples[i_br].0;
    // fit window: from the last sample before the drop (N_c still ~N_c0) to the end fraction
    let start = i_br.saturating_sub(1);
    let stop_level = rules.fit_end_fraction * n0 as f64;
    let end = samples[start..]
        .iter()
        .position(|&(_, n)| (n as f64) <= stop_level)
        .map(|p| start + p)
        .unwrap_or(samples.len() - 1);
    let rate = -linear_slope(&samples[start..=end]);
    let instantaneous = t_first <= rules.instantaneous_tau_f * tau_f;
    Outcome {
        kind: if instantaneous {
            OutcomeKind::Instantaneous
        } else {
            OutcomeKind::Delayed
        },
        t_br: Some(if instantaneous { 0.0 } else { t_first }),
        t_first_drop: Some(t_first),
        breakup_rate: rate.max(0.0),
        conclusive: true,
        n_c0: n0,
    }
}

/// Least-squares slope of N against t (0 for fewer than two distinct times).
pub fn linear_slope(samples: &[(f64, usize)]) -> f64 {
    let m = samples.len() as f64;
    if samples.len() < 2 {
        return 0.0;
    }
    let tm = samples.iter().map(|s| s.0).sum::<f64>() / m;
    let nm = samples.iter().map(|s| s.1 as f64).sum::<f64>() / m;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &(t, n) in samples {
        sxy += (t - tm) * (n as f64 - nm);
        sxx += (t - tm) * (t - tm);
    }
    if sxx > 0.0 { sxy / sxx } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn delayed_breakup_with_linear_decay() {
        // N_c = 1000 until t = 0.05 s, then decays at 5000 /s; tau_f = 1e-3 s.
        let s: Vec<(f64, usize)> = (0..400)
            .map(|i| {
                let t = i as f64 * 1e-3 / 2.0;
                let n = if t < 0.05 {
                    1000.0
                } else {
                    (1000.0 - 5000.0 * (t - 0.05)).max(0.0)
                };
                (t, n.round() as usize)
            })
            .collect();
        let o = analyse(&s, 1e-3, &OutcomeRules::default());
        assert_eq!(o.kind, OutcomeKind::Delayed);
        // drop of 10 particles needs 2 ms after onset
        assert!((o.t_br.unwrap() - 0.052).abs() < 1e-3, "{:?}", o.t_br);
        assert_relative_eq!(o.breakup_rate, 5000.0, max_relative = 0.02);
    }

    #[test]
    fn instantaneous_and_none() {
        let fast: Vec<(f64, usize)> = (0..100).map(|i| (i as f64 * 1e-4, 500 - 4 * i)).collect();
        let o = analyse(&fast, 1e-3, &OutcomeRules::default());
        assert_eq!(o.kind, OutcomeKind::Instantaneous);
        assert_eq!(o.t_br, Some(0.0));
        assert_relative_eq!(o.breakup_rate, 4e4, max_relative = 1e-9);

        let flat: Vec<(f64, usize)> = (0..100).map(|i| (i as f64 * 1e-2, 500 - (i % 2))).collect();
        let o = analyse(&flat, 1e-3, &OutcomeRules::default());
        assert_eq!(o.kind, OutcomeKind::None);
        assert_eq!(o.t_br, None);
        assert_eq!(o.breakup_rate, 0.0);
        assert!(!o.conclusive); // 0.99 s < 1000 tau_f = 1 s
    }
}
