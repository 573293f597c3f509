//! The appendix-A analysis of a dataset: per cohesion law and Ad, the total-effect index of
//! each input on each QoI (see [`super`] for the estimators).

use super::data::{Cohesion, INPUT_COLUMNS, SensitivityRow};
use super::factorial::{Estimator, discrete_total_indices};
use super::{Qoi, SensitivityError, transformed_breakup_time};
use std::collections::BTreeMap;

/// The total-effect index of one input in one group.
#[derive(Debug, Clone, PartialEq)]
pub struct InputIndex {
    /// The input, by its column name.
    pub name: &'static str,
    /// S_Ti (0 when the input takes one level, or Var(Y) = 0).
    pub total: f64,
    /// Its levels in the group, as written in the file, in increasing order.
    pub levels: Vec<String>,
    /// The input takes one level in the group: no variance to attribute to it.
    pub single_level: bool,
}

/// The indices of one QoI for one (cohesion law, Ad) group.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupResult {
    /// The cohesion law.
    pub cohesion: Cohesion,
    /// The nominal Ad.
    pub ad: f64,
    /// The QoI.
    pub qoi: Qoi,
    /// The estimator used.
    pub estimator: Estimator,
    /// Rows (runs) in the group.
    pub rows: usize,
    /// Distinct design points (level combinations).
    pub design_points: usize,
    /// Size of the full factorial of the observed levels.
    pub grid_points: usize,
    /// Mean of the QoI over the grid.
    pub mean: f64,
    /// Var(QoI) over the grid.
    pub variance: f64,
    /// Var(QoI) = 0: every index is 0 by convention.
    pub zero_variance: bool,
    /// Pooled variance between realisations of one design point, if any has two.
    pub replicate_variance: Option<f64>,
    /// t_br only: t̄ of (A3), the mean finite t_br/tau_f of the group (`None`: no breakup).
    pub t_br_mean: Option<f64>,
    /// Surrogate only: RMS residual of the fit at the design points.
    pub residual_rms: f64,
    /// Surrogate only: pairwise terms the design identified.
    pub interaction_terms: usize,
    /// The indices, one per input of [`INPUT_COLUMNS`].
    pub inputs: Vec<InputIndex>,
    /// Remarks a reader needs (confounded inputs, zero variance).
    pub notes: Vec<String>,
}

/// Groups rows by (cohesion law, Ad) and computes each input's total-effect index on each QoI
/// of `qois` (t_br and rate; a regime is not in the dataset). Groups come in the order of the
/// cohesion laws (gu, hamaker, jkr), then increasing Ad, then the order of `qois`.
pub fn analyse(
    rows: &[SensitivityRow],
    qois: &[Qoi],
) -> Result<Vec<GroupResult>, SensitivityError> {
    if let Some(q) = qois.iter().find(|q| **q == Qoi::Regime) {
        return Err(SensitivityError::Design(format!(
            "QoI `{}` is not in the dataset (allowed: t_br, rate)",
            q.as_str()
        )));
    }
    let mut groups: BTreeMap<(Cohesion, u64), Vec<&SensitivityRow>> = BTreeMap::new();
    for r in rows {
        // Ad > 0, so its bits sort as the values do.
        groups
            .entry((r.cohesion, r.ad.to_bits()))
            .or_default()
            .push(r);
    }
    let mut out = Vec::new();
    for ((cohesion, _), group) in groups {
        let ad = group[0].ad;
        // Levels per input, sorted, and each row's level indices.
        let mut levels: Vec<Vec<f64>> = Vec::new();
        let mut labels: Vec<Vec<String>> = Vec::new();
        for i in 0..INPUT_COLUMNS.len() {
            let mut keyed: Vec<(f64, String)> = group
                .iter()
                .map(|r| (r.input_key(i), r.input_label(i)))
                .collect();
            keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
            keyed.dedup_by(|a, b| a.0 == b.0);
            levels.push(keyed.iter().map(|k| k.0).collect());
            labels.push(keyed.into_iter().map(|k| k.1).collect());
        }
        if cohesion != Cohesion::Jkr && levels[0].contains(&-1.0) {
            // Cannot happen: the reader requires a stiffness for gu and hamaker.
            return Err(SensitivityError::Design("missing stiffness".into()));
        }
        let counts: Vec<usize> = levels.iter().map(Vec::len).collect();
        let x: Vec<Vec<usize>> = group
            .iter()
            .map(|r| {
                (0..INPUT_COLUMNS.len())
                    .map(|i| {
                        let k = r.input_key(i);
                        levels[i].iter().position(|&v| v == k).unwrap_or(0)
                    })
                    .collect()
            })
            .collect();
        for &qoi in qois {
            let (y, t_br_mean) = match qoi {
                Qoi::TBr => {
                    let s: Vec<f64> = group.iter().map(|r| r.t_br_over_tau_f).collect();
                    transformed_breakup_time(&s)
                }
                _ => (group.iter().map(|r| r.breakup_rate_tau_p).collect(), None),
            };
            let obs: Vec<(Vec<usize>, f64)> = x.iter().cloned().zip(y).collect();
            let d = discrete_total_indices(&counts, &obs)?;
            let mut notes = Vec::new();
            if d.grid.zero_variance {
                notes.push(format!(
                    "Var({}) = 0 in this group: every index is 0",
                    qoi.as_str()
                ));
            }
            if !d.confounded.is_empty() {
                let names: Vec<&str> = d.confounded.iter().map(|&i| INPUT_COLUMNS[i]).collect();
                notes.push(format!(
                    "{} never changed alone in this group: its effect is attributed to the inputs that changed with it",
                    names.join(", ")
                ));
            }
            let inputs = (0..INPUT_COLUMNS.len())
                .map(|i| InputIndex {
                    name: INPUT_COLUMNS[i],
                    total: d.grid.total[i],
                    levels: labels[i].clone(),
                    single_level: counts[i] == 1,
                })
                .collect();
            out.push(GroupResult {
                cohesion,
                ad,
                qoi,
                estimator: d.estimator,
                rows: group.len(),
                design_points: d.design_points,
                grid_points: d.grid_points,
                mean: d.grid.mean,
                variance: d.grid.variance,
                zero_variance: d.grid.zero_variance,
                replicate_variance: d.replicate_variance,
                t_br_mean,
                residual_rms: d.residual_rms,
                interaction_terms: d.interaction_terms,
                inputs,
                notes,
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::sensitivity::data::parse_sensitivity_csv;
    use std::path::Path;

    #[test]
    fn groups_by_law_and_ad_and_flags_single_levels() {
        let text = "cohesion,stiffness,restitution,coupling,fluid_torque,ad,realisation,outcome,t_br_over_tau_f,breakup_rate_tau_p,end_tau_f\n\
            gu,100,0.9,two_way,0,3,1,delayed,10,1.0,100\n\
            gu,100,0.9,two_way,0,3,2,delayed,14,1.2,100\n\
            gu,1000,0.9,two_way,0,3,1,delayed,12,1.1,100\n\
            gu,100,0.9,one_way,0,3,1,instantaneous,0,9.0,100\n\
            gu,100,0.9,two_way,1,3,1,none,inf,0,100\n\
            gu,100,0.9,two_way,0,0.3,1,instantaneous,0,5,100\n\
            gu,100,0.9,one_way,0,0.3,1,instantaneous,0,8,100\n";
        let rows = parse_sensitivity_csv(text, Path::new("a.csv")).unwrap();
        let r = analyse(&rows, &[Qoi::TBr, Qoi::Rate]).unwrap();
        assert_eq!(r.len(), 4);
        assert_eq!((r[0].ad, r[0].qoi), (0.3, Qoi::TBr));
        // Ad = 0.3: everything breaks up at once, t^ has no variance.
        assert!(r[0].zero_variance && r[0].inputs.iter().all(|i| i.total == 0.0));
        assert_eq!(r[0].estimator, Estimator::FullFactorial);
        assert!(r[0].inputs[0].single_level && !r[0].inputs[2].single_level);
        // Ad = 0.3, rate: only the coupling varies and it explains everything.
        assert!((r[1].inputs[2].total - 1.0).abs() < 1e-12);
        // Ad = 3: one at a time around the baseline, the surrogate is used.
        let t = &r[2];
        assert_eq!(
            (t.estimator, t.rows, t.design_points, t.grid_points),
            (Estimator::Surrogate, 5, 4, 8)
        );
        assert_eq!(t.t_br_mean, Some(9.0));
        assert!(t.replicate_variance.unwrap() > 0.0);
        assert!(t.inputs[1].single_level);
        assert!(t.inputs[2].total > t.inputs[0].total && t.inputs[3].total > t.inputs[0].total);
        assert!(analyse(&rows, &[Qoi::Regime]).is_err());
    }
}
