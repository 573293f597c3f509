//! Writing a [`FitReport`]: the JSON of `gtab calibrate --json`, the FIT.toml that loads as
//! [`crate::model::Coefficients`], and the human-readable summary.

use super::fit::FitReport;
use super::loss::Param;
use crate::model::Coefficients;
use serde_json::{Map, Value, json};
use std::fmt::Write as _;

fn num(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn opt(v: Option<f64>) -> Value {
    v.map_or(Value::Null, num)
}

impl FitReport {
    /// The JSON object of `gtab calibrate --json`: c_f, c_k, c_d, c_b, c_f_over_c_b, c_theta,
    /// rate_constant, ad_eta_crit, ad_eta_instant; `<key>_uncertainty` for every fitted value;
    /// loss, n_cases, the identifiability analysis, the per-case residuals and the side fits.
    pub fn to_json(&self) -> Value {
        let c = &self.coefficients;
        let mut m = Map::new();
        for (k, v) in [
            ("c_f", c.c_f),
            ("c_k", c.c_k),
            ("c_d", c.c_d),
            ("c_b", c.c_b),
            ("c_f_over_c_b", self.c_f_over_c_b.0),
            ("c_theta", c.c_theta),
            ("rate_constant", c.rate_constant),
            ("ad_eta_crit", c.ad_eta_crit),
            ("ad_eta_instant", c.ad_eta_instant),
        ] {
            m.insert(k.into(), num(v));
        }
        for (p, u) in &self.uncertainty {
            m.insert(format!("{}_uncertainty", p.name()), opt(*u));
        }
        m.insert("c_f_over_c_b_uncertainty".into(), opt(self.c_f_over_c_b.1));
        if let Some(t) = &self.theta {
            m.insert("c_theta_uncertainty".into(), opt(t.c_theta_uncertainty));
        }
        if let Some(r) = &self.rate {
            m.insert(
                "rate_constant_uncertainty".into(),
                opt(r.rate_constant_uncertainty),
            );
            if r.ad_eta_crit.is_some() {
                m.insert(
                    "ad_eta_crit_uncertainty".into(),
                    opt(r.ad_eta_crit_uncertainty),
                );
            }
        }
        for (name, (v, u)) in &self.combinations {
            m.insert((*name).into(), num(*v));
            m.insert(format!("{name}_uncertainty"), opt(*u));
        }
        m.insert("loss".into(), num(self.loss));
        m.insert("start_loss".into(), num(self.start_loss));
        m.insert("n_cases".into(), json!(self.residuals.len()));
        m.insert("n_instantaneous".into(), json!(self.counts.0));
        m.insert("n_delayed".into(), json!(self.counts.1));
        m.insert("n_none".into(), json!(self.counts.2));
        m.insert("s_ref_t_br_over_tau_f".into(), num(self.s_ref));
        m.insert("evaluations".into(), json!(self.evaluations));
        let fixed: Map<String, Value> = self
            .fixed
            .iter()
            .map(|(p, v)| (p.name().to_string(), num(*v)))
            .collect();
        m.insert("fixed".into(), Value::Object(fixed));
        let id = &self.identifiability;
        let dir = |comps: &[(Param, f64)]| -> Value {
            Value::Object(
                comps
                    .iter()
                    .map(|(p, x)| (p.name().to_string(), num(*x)))
                    .collect(),
            )
        };
        m.insert(
            "identifiability".into(),
            json!({
                "singular_values": id.singular_values.iter().map(|&s| num(s)).collect::<Vec<_>>(),
                "null_directions": id.null_directions.iter().map(|d| json!({
                    "components": dir(&d.components),
                    "relative_singular_value": num(d.relative_singular_value),
                    "fixed": d.fixed.name(),
                })).collect::<Vec<_>>(),
                "weak_directions": id.weak_directions.iter().map(|(c, r)| json!({
                    "components": dir(c),
                    "relative_singular_value": num(*r),
                })).collect::<Vec<_>>(),
                "message": id.message,
            }),
        );
        m.insert(
            "residuals".into(),
            Value::Array(
                self.residuals
                    .iter()
                    .map(|r| {
                        json!({
                            "label": r.label,
                            "ad_eta": num(r.ad_eta),
                            "re_lambda": num(r.re_lambda),
                            "d_over_dp": num(r.d_over_dp),
                            "outcome": outcome(r.data_t_br_over_tau_f),
                            "t_br_over_tau_f": num(r.data_t_br_over_tau_f),
                            "model_outcome": outcome(r.model_t_br_over_tau_f),
                            "model_t_br_over_tau_f": num(r.model_t_br_over_tau_f),
                            "residual": num(r.residual),
                        })
                    })
                    .collect(),
            ),
        );
        m.insert(
            "rate_fit".into(),
            self.rate.as_ref().map_or(Value::Null, |r| {
                json!({
                    "rate_constant": num(r.rate_constant),
                    "rate_constant_uncertainty": opt(r.rate_constant_uncertainty),
                    "ad_eta_crit": opt(r.ad_eta_crit),
                    "ad_eta_crit_uncertainty": opt(r.ad_eta_crit_uncertainty),
                    "n_cases": r.n_cases,
                })
            }),
        );
        m.insert(
            "instant_fit".into(),
            self.instant.as_ref().map_or(Value::Null, |f| {
                json!({
                    "ad_eta_instant": num(f.ad_eta_instant),
                    "between": [num(f.between.0), num(f.between.1)],
                    "misclassified": f.misclassified,
                })
            }),
        );
        m.insert(
            "theta_fit".into(),
            self.theta.as_ref().map_or(Value::Null, |t| {
                json!({
                    "c_theta": num(t.c_theta),
                    "c_theta_uncertainty": opt(t.c_theta_uncertainty),
                    "n_cases": t.n_cases,
                })
            }),
        );
        Value::Object(m)
    }

    /// The FIT.toml text: a `[coefficients]` table that [`Coefficients::load`] reads, and a
    /// `[fit]` table (ignored by it) with the uncertainties and the identifiability message.
    pub fn to_toml(&self, source: &str) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# G-TAB coefficients fitted by `gtab calibrate` to {source}."
        );
        let _ = writeln!(
            s,
            "# Loads with Coefficients::load / `gtab predict --coefficients`."
        );
        s.push_str(&self.coefficients.to_toml_string());
        let mut fit = toml::Table::new();
        fit.insert("dataset".into(), source.into());
        fit.insert("n_cases".into(), (self.residuals.len() as i64).into());
        fit.insert("loss".into(), self.loss.into());
        fit.insert("c_f_over_c_b".into(), self.c_f_over_c_b.0.into());
        fit.insert(
            "fixed".into(),
            toml::Value::Array(self.fixed.iter().map(|(p, _)| p.name().into()).collect()),
        );
        fit.insert(
            "identifiability".into(),
            self.identifiability.message.clone().into(),
        );
        let mut unc = toml::Table::new();
        let j = self.to_json();
        if let Value::Object(m) = &j {
            for (k, v) in m {
                if let Some(key) = k.strip_suffix("_uncertainty")
                    && let Some(x) = v.as_f64()
                {
                    unc.insert(key.into(), x.into());
                }
            }
        }
        fit.insert("uncertainty".into(), toml::Value::Table(unc));
        let mut w = toml::Table::new();
        w.insert("fit".into(), toml::Value::Table(fit));
        s.push('\n');
        s.push_str(&toml::to_string(&w).unwrap_or_default());
        s
    }

    /// A human-readable summary: coefficients with uncertainties against the paper's, the
    /// identifiability analysis, the side fits and the residual of every case.
    pub fn summary(&self) -> String {
        let paper = Coefficients::default();
        let c = &self.coefficients;
        let mut s = String::new();
        let fixed = |p: &str| self.fixed.iter().any(|(q, _)| q.name() == p);
        let unc = |key: &str| -> String {
            let j = self.to_json();
            match j.get(format!("{key}_uncertainty")).and_then(Value::as_f64) {
                Some(u) => format!("+- {u:.3e}"),
                None if fixed(key) => "(fixed)".into(),
                None => "".into(),
            }
        };
        let _ = writeln!(
            s,
            "{:<18} {:>12} {:<14} {:>10}",
            "coefficient", "fitted", "1-sigma", "paper"
        );
        for (k, v, p) in [
            ("c_f", c.c_f, paper.c_f),
            ("c_k", c.c_k, paper.c_k),
            ("c_d", c.c_d, paper.c_d),
            ("c_b", c.c_b, paper.c_b),
            ("c_f_over_c_b", self.c_f_over_c_b.0, paper.c_f / paper.c_b),
            ("c_theta", c.c_theta, paper.c_theta),
            ("rate_constant", c.rate_constant, paper.rate_constant),
            ("ad_eta_crit", c.ad_eta_crit, paper.ad_eta_crit),
        ] {
            let _ = writeln!(s, "{k:<18} {v:>12.4e} {:<14} {p:>10.4e}", unc(k));
        }
        for (name, (v, u)) in &self.combinations {
            let p = match *name {
                "c_f_over_c_k_c_b" => paper.c_f / (paper.c_k * paper.c_b),
                _ => paper.c_d / paper.c_k,
            };
            let u = u.map_or(String::new(), |u| format!("+- {u:.3e}"));
            let _ = writeln!(s, "{name:<18} {v:>12.4e} {u:<14} {p:>10.4e}");
        }
        let _ = writeln!(
            s,
            "cases: {} ({} instantaneous, {} delayed, {} no breakup); loss {:.4e} (start {:.4e}); {} evaluations",
            self.residuals.len(),
            self.counts.0,
            self.counts.1,
            self.counts.2,
            self.loss,
            self.start_loss,
            self.evaluations
        );
        let _ = writeln!(s, "identifiability: {}", self.identifiability.message);
        match &self.rate {
            Some(r) => {
                let _ = writeln!(
                    s,
                    "breakup rate (4.15) from {} cases: rate constant {:.4} {}, Ad_eta,crit {}",
                    r.n_cases,
                    r.rate_constant,
                    r.rate_constant_uncertainty
                        .map_or(String::new(), |u| format!("+- {u:.3}")),
                    r.ad_eta_crit
                        .map_or("not determined (kept)".into(), |a| format!(
                            "{a:.4} {}",
                            r.ad_eta_crit_uncertainty
                                .map_or(String::new(), |u| format!("+- {u:.3}"))
                        ))
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "breakup rate: no breakup_rate data, rate constant and Ad_eta,crit kept"
                );
            }
        }
        match &self.instant {
            Some(f) => {
                let _ = writeln!(
                    s,
                    "Ad_eta,instant {:.4}: between the largest instantaneous case (Ad_eta {:.4}) and the smallest delayed one ({:.4}), {} case(s) on the wrong side",
                    f.ad_eta_instant, f.between.0, f.between.1, f.misclassified
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "Ad_eta,instant kept at {} (the data do not have both instantaneous and delayed cases)",
                    self.coefficients.ad_eta_instant
                );
            }
        }
        match &self.theta {
            Some(t) => {
                let _ = writeln!(
                    s,
                    "granular temperature (4.6) from {} cases: C_Theta {:.4}",
                    t.n_cases, t.c_theta
                );
            }
            None => {
                let _ = writeln!(s, "granular temperature: no data, C_Theta kept");
            }
        }
        let _ = writeln!(
            s,
            "{:<34} {:>8} {:>7} {:>12} {:>12} {:>10}",
            "case", "Ad_eta", "Re_lam", "t_br/tau_f", "model", "residual"
        );
        for r in &self.residuals {
            let _ = writeln!(
                s,
                "{:<34} {:>8.3} {:>7.1} {:>12} {:>12} {:>10.2e}",
                r.label,
                r.ad_eta,
                r.re_lambda,
                fmt_t(r.data_t_br_over_tau_f),
                fmt_t(r.model_t_br_over_tau_f),
                r.residual
            );
        }
        s
    }
}

fn outcome(s: f64) -> &'static str {
    if s == 0.0 {
        "instantaneous"
    } else if s.is_infinite() {
        "none"
    } else {
        "delayed"
    }
}

fn fmt_t(s: f64) -> String {
    if s.is_infinite() {
        "none".into()
    } else {
        format!("{s:.4}")
    }
}
