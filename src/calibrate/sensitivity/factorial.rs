//! Total-effect indices of discrete inputs: exact on a full factorial, or through an
//! additive-plus-pairwise surrogate when the design is not one (formulas in [`super`]).

use super::SensitivityError;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Which estimator gave the indices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Estimator {
    /// The rows cover every level combination: (A2) exactly on the grid.
    FullFactorial,
    /// A fitted additive-plus-pairwise model on the full factorial of the observed levels.
    Surrogate,
}

impl Estimator {
    /// `full_factorial` or `surrogate`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Estimator::FullFactorial => "full_factorial",
            Estimator::Surrogate => "surrogate",
        }
    }
}

/// Total-effect indices on a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct FactorialIndices {
    /// S_Ti per input (0 for an input with one level, or when Var(Y) = 0).
    pub total: Vec<f64>,
    /// Mean of Y over the grid.
    pub mean: f64,
    /// Var(Y) over the grid (population variance).
    pub variance: f64,
    /// Var(Y) is zero (to round-off): the indices are 0 by convention.
    pub zero_variance: bool,
}

/// Var(Y) below this fraction of max |Y|^2 is round-off (the surrogate's values carry some).
const ZERO_VARIANCE: f64 = 1e-24;

/// (A2) exactly on a full factorial: `levels[i]` levels for input i, `y` in row-major order
/// (the last input's level varies fastest), every level combination equally likely.
pub fn factorial_total_indices(
    levels: &[usize],
    y: &[f64],
) -> Result<FactorialIndices, SensitivityError> {
    let n: usize = levels.iter().product();
    if levels.contains(&0) || n != y.len() || y.is_empty() {
        return Err(SensitivityError::Design(format!(
            "a grid of {levels:?} levels needs {n} values, got {}",
            y.len()
        )));
    }
    if let Some(v) = y.iter().find(|v| !v.is_finite()) {
        return Err(SensitivityError::Design(format!(
            "the QoI must be finite on the grid, got {v}"
        )));
    }
    let mean = y.iter().sum::<f64>() / n as f64;
    let variance = y.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64;
    let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let zero_variance = variance <= ZERO_VARIANCE * scale * scale;
    let mut total = vec![0.0; levels.len()];
    if !zero_variance {
        let mut stride = 1;
        for i in (0..levels.len()).rev() {
            let l = levels[i];
            if l > 1 {
                // Every grid point with x_i at its first level starts one line along input i.
                let mut sum = 0.0;
                for g in (0..n).filter(|g| (g / stride) % l == 0) {
                    let line = (0..l).map(|a| y[g + a * stride]);
                    let m = line.clone().sum::<f64>() / l as f64;
                    sum += line.map(|v| (v - m) * (v - m)).sum::<f64>() / l as f64;
                }
                let s = sum / (n / l) as f64 / variance;
                // Below 1e-12 an index is the round-off of a constant line (e.g. a surrogate's).
                total[i] = if s < 1e-12 { 0.0 } else { s };
            }
            stride *= l;
        }
    }
    Ok(FactorialIndices {
        total,
        mean,
        variance,
        zero_variance,
    })
}

/// Total-effect indices of a discrete design, with how they were obtained.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteIndices {
    /// The estimator used.
    pub estimator: Estimator,
    /// S_Ti, Var(Y), mean and the zero-variance flag (on the data or the surrogate's grid).
    pub grid: FactorialIndices,
    /// Number of distinct design points (level combinations) in the data.
    pub design_points: usize,
    /// Size of the full factorial, prod L_i.
    pub grid_points: usize,
    /// Pooled within-point variance of the replicates, `None` when no point has two.
    pub replicate_variance: Option<f64>,
    /// Surrogate only: the terms fitted (intercept included) and the pairwise ones among them.
    pub terms: usize,
    /// Surrogate only: pairwise terms fitted.
    pub interaction_terms: usize,
    /// Surrogate only: inputs with a main effect the design cannot tell from others' (confounded).
    pub confounded: Vec<usize>,
    /// Surrogate only: root-mean-square residual of the fit at the design points.
    pub residual_rms: f64,
}

/// (A2) for discrete inputs from observations `(levels of each input, Y)`: `level_counts[i]`
/// levels for input i, indices `0..level_counts[i]`. Observations of one level combination are
/// averaged; the full-factorial formula is used when every combination is observed, else the
/// surrogate (see [`super`]).
pub fn discrete_total_indices(
    level_counts: &[usize],
    observations: &[(Vec<usize>, f64)],
) -> Result<DiscreteIndices, SensitivityError> {
    let d = level_counts.len();
    let n_grid: usize = level_counts.iter().product();
    if observations.is_empty() || n_grid == 0 {
        return Err(SensitivityError::Design("no observations".into()));
    }
    // Design-point means, indexed by the row-major grid index.
    let mut sum = vec![0.0; n_grid];
    let mut sum_sq = vec![0.0; n_grid];
    let mut count = vec![0usize; n_grid];
    for (x, y) in observations {
        if x.len() != d || x.iter().zip(level_counts).any(|(a, l)| a >= l) {
            return Err(SensitivityError::Design(format!(
                "levels {x:?} do not fit the counts {level_counts:?}"
            )));
        }
        if !y.is_finite() {
            return Err(SensitivityError::Design(format!(
                "the QoI must be finite, got {y}"
            )));
        }
        let g = x.iter().zip(level_counts).fold(0, |g, (a, l)| g * l + a);
        sum[g] += y;
        sum_sq[g] += y * y;
        count[g] += 1;
    }
    let observed: Vec<usize> = (0..n_grid).filter(|&g| count[g] > 0).collect();
    let mean_at = |g: usize| sum[g] / count[g] as f64;
    let replicated: usize = observed.iter().map(|&g| count[g] - 1).sum();
    let replicate_variance = (replicated > 0).then(|| {
        let ss: f64 = observed
            .iter()
            .map(|&g| (sum_sq[g] - sum[g] * sum[g] / count[g] as f64).max(0.0))
            .sum();
        ss / replicated as f64
    });
    let mut out = DiscreteIndices {
        estimator: Estimator::FullFactorial,
        grid: FactorialIndices {
            total: vec![],
            mean: 0.0,
            variance: 0.0,
            zero_variance: true,
        },
        design_points: observed.len(),
        grid_points: n_grid,
        replicate_variance,
        terms: 0,
        interaction_terms: 0,
        confounded: vec![],
        residual_rms: 0.0,
    };
    if observed.len() == n_grid {
        let y: Vec<f64> = (0..n_grid).map(mean_at).collect();
        out.grid = factorial_total_indices(level_counts, &y)?;
        return Ok(out);
    }
    let unravel = |mut g: usize| -> Vec<usize> {
        let mut x = vec![0; d];
        for i in (0..d).rev() {
            x[i] = g % level_counts[i];
            g /= level_counts[i];
        }
        x
    };
    let points: Vec<Vec<usize>> = observed.iter().map(|&g| unravel(g)).collect();
    let y = DVector::from_iterator(points.len(), observed.iter().map(|&g| mean_at(g)));
    // Reference level: the most frequent among the design points (lowest on a tie).
    let reference: Vec<usize> = (0..d)
        .map(|i| {
            let mut freq = vec![0usize; level_counts[i]];
            for x in &points {
                freq[x[i]] += 1;
            }
            (0..level_counts[i])
                .max_by_key(|&a| (freq[a], std::cmp::Reverse(a)))
                .unwrap_or(0)
        })
        .collect();
    let candidates = surrogate_terms(level_counts, &reference);
    // Keep the terms whose column is independent of those kept (Gram-Schmidt, twice).
    let mut basis: Vec<DVector<f64>> = Vec::new();
    let mut kept: Vec<Term> = Vec::new();
    let mut confounded = Vec::new();
    for t in candidates {
        let col = DVector::from_iterator(points.len(), points.iter().map(|x| t.value(x)));
        let norm = col.norm();
        let mut r = col.clone();
        for _ in 0..2 {
            for q in &basis {
                r -= q * q.dot(&r);
            }
        }
        if norm > 0.0 && r.norm() > 1e-10 * norm {
            basis.push(r.normalize());
            kept.push(t);
        } else if let Term::Main(i, _) = t
            && !confounded.contains(&i)
        {
            confounded.push(i);
        }
    }
    let x = DMatrix::from_fn(points.len(), kept.len(), |r, c| kept[c].value(&points[r]));
    let beta = x
        .clone()
        .svd(true, true)
        .solve(&y, 1e-12)
        .map_err(|e| SensitivityError::Design(format!("surrogate fit failed: {e}")))?;
    let residual = &x * &beta - &y;
    let on_grid: Vec<f64> = (0..n_grid)
        .map(|g| {
            let p = unravel(g);
            kept.iter()
                .zip(beta.iter())
                .map(|(t, b)| b * t.value(&p))
                .sum()
        })
        .collect();
    out.estimator = Estimator::Surrogate;
    out.grid = factorial_total_indices(level_counts, &on_grid)?;
    out.terms = kept.len();
    out.interaction_terms = kept.iter().filter(|t| matches!(t, Term::Pair(..))).count();
    out.confounded = confounded;
    out.residual_rms = (residual.norm_squared() / points.len() as f64).sqrt();
    Ok(out)
}

/// A surrogate term: the intercept, [x_i = a], or [x_i = a][x_j = b].
#[derive(Debug, Clone, Copy)]
enum Term {
    One,
    Main(usize, usize),
    Pair((usize, usize), (usize, usize)),
}

impl Term {
    fn value(&self, x: &[usize]) -> f64 {
        let hit = match *self {
            Term::One => true,
            Term::Main(i, a) => x[i] == a,
            Term::Pair((i, a), (j, b)) => x[i] == a && x[j] == b,
        };
        if hit { 1.0 } else { 0.0 }
    }
}

/// The candidate terms in order: intercept, main effects, pairs (non-reference levels only).
fn surrogate_terms(level_counts: &[usize], reference: &[usize]) -> Vec<Term> {
    let d = level_counts.len();
    let others = |i: usize| (0..level_counts[i]).filter(move |&a| a != reference[i]);
    let mut t = vec![Term::One];
    for i in 0..d {
        t.extend(others(i).map(|a| Term::Main(i, a)));
    }
    for i in 0..d {
        for j in i + 1..d {
            for a in others(i) {
                t.extend(others(j).map(|b| Term::Pair((i, a), (j, b))));
            }
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Y = x1 + 2 x2 + x1 x3 on {0,1}^3: Var(Y) = 27/16, and by hand
    /// S_T1 = (5/8)/(27/16) = 10/27, S_T2 = 1/(27/16) = 16/27, S_T3 = (1/8)/(27/16) = 2/27.
    #[test]
    fn full_factorial_matches_the_hand_computed_indices() {
        let f = |x: &[usize]| x[0] as f64 + 2.0 * x[1] as f64 + (x[0] * x[2]) as f64;
        let mut y = Vec::new();
        let mut obs = Vec::new();
        for a in 0..2 {
            for b in 0..2 {
                for c in 0..2 {
                    y.push(f(&[a, b, c]));
                    // Two replicates per point, symmetric about the value: the same means.
                    obs.push((vec![a, b, c], f(&[a, b, c]) + 0.1));
                    obs.push((vec![a, b, c], f(&[a, b, c]) - 0.1));
                }
            }
        }
        let r = factorial_total_indices(&[2, 2, 2], &y).unwrap();
        assert!((r.variance - 27.0 / 16.0).abs() < 1e-15);
        for (got, want) in r.total.iter().zip([10.0 / 27.0, 16.0 / 27.0, 2.0 / 27.0]) {
            assert!((got - want).abs() < 1e-14, "{got} vs {want}");
        }
        let d = discrete_total_indices(&[2, 2, 2], &obs).unwrap();
        assert_eq!(d.estimator, Estimator::FullFactorial);
        for (got, want) in d.grid.total.iter().zip(&r.total) {
            assert!((got - want).abs() < 1e-14);
        }
        assert!((d.replicate_variance.unwrap() - 0.02).abs() < 1e-12);
    }

    /// A one-at-a-time design of an additive function: the surrogate recovers it exactly, so its
    /// indices are those of the function on the full factorial.
    #[test]
    fn surrogate_recovers_an_additive_function_from_a_one_at_a_time_design() {
        let levels = [3, 2, 2, 1];
        let g = |x: &[usize]| [0.0, 1.5, -4.0][x[0]] + [0.0, 2.0][x[1]] + [0.0, 0.25][x[2]];
        let base = vec![1, 0, 0, 0];
        let mut obs = vec![(base.clone(), g(&base))];
        for (i, &l) in levels.iter().enumerate() {
            for a in (0..l).filter(|&a| a != base[i]) {
                let mut x = base.clone();
                x[i] = a;
                obs.push((x.clone(), g(&x)));
            }
        }
        obs.push((base.clone(), g(&base)));
        let d = discrete_total_indices(&levels, &obs).unwrap();
        assert_eq!(d.estimator, Estimator::Surrogate);
        assert_eq!((d.design_points, d.grid_points), (5, 12));
        assert_eq!((d.terms, d.interaction_terms), (5, 0));
        assert!(d.confounded.is_empty() && d.residual_rms < 1e-12);
        let mut y = Vec::new();
        for a in 0..3 {
            for b in 0..2 {
                for c in 0..2 {
                    y.push(g(&[a, b, c, 0]));
                }
            }
        }
        let exact = factorial_total_indices(&levels, &y).unwrap();
        assert!((d.grid.variance / exact.variance - 1.0).abs() < 1e-12);
        for (got, want) in d.grid.total.iter().zip(&exact.total) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        assert_eq!(d.grid.total[3], 0.0);
        // An additive function: the total indices are the first-order ones and sum to 1.
        assert!((d.grid.total.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn an_identified_interaction_is_fitted_and_confounded_inputs_are_reported() {
        // Full factorial minus one corner: the pair term of x1, x2 is identified.
        let f = |x: &[usize]| x[0] as f64 + 3.0 * (x[0] * x[1]) as f64;
        let mut obs = vec![];
        for x in [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1]] {
            obs.push((x.to_vec(), f(&x)));
        }
        let d = discrete_total_indices(&[2, 2, 2], &obs).unwrap();
        assert_eq!(d.estimator, Estimator::Surrogate);
        assert_eq!(d.interaction_terms, 1);
        assert!(d.residual_rms < 1e-12);
        assert!(d.grid.total[2].abs() < 1e-12);
        // x1 and x2 always change together: x2's effect cannot be told apart.
        let obs = vec![(vec![0, 0], 0.0), (vec![1, 1], 1.0)];
        let d = discrete_total_indices(&[2, 2], &obs).unwrap();
        assert_eq!(d.confounded, vec![1]);
    }

    #[test]
    fn zero_variance_and_bad_grids() {
        let r = factorial_total_indices(&[2, 3], &[1.0; 6]).unwrap();
        assert!(r.zero_variance && r.total == vec![0.0, 0.0]);
        assert!(factorial_total_indices(&[2, 3], &[1.0; 5]).is_err());
        assert!(factorial_total_indices(&[2], &[1.0, f64::NAN]).is_err());
        assert!(discrete_total_indices(&[2], &[(vec![2], 1.0)]).is_err());
    }
}
