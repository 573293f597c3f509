//! Monte-Carlo total-effect indices of continuous inputs: the Saltelli A/B/AB_i sampling scheme
//! with Jansen's (1999) estimator (formula in [`super`]). Inputs are points of the unit cube;
//! the caller maps them to its ranges.

use super::SensitivityError;
use rand::{RngExt, SeedableRng};

/// The N (d + 2) points of the Saltelli scheme: A, B, then AB_1 ... AB_d (A with column i from
/// B), each block N points of d coordinates in [0, 1), drawn from a seeded ChaCha8 generator so
/// that a run is reproducible.
#[derive(Debug, Clone)]
pub struct SaltelliDesign {
    dims: usize,
    samples: usize,
    a: Vec<f64>,
    b: Vec<f64>,
}

impl SaltelliDesign {
    /// Draws A and B: `samples` (N >= 2) base points in `dims` (d >= 1) dimensions.
    pub fn new(dims: usize, samples: usize, seed: u64) -> Result<Self, SensitivityError> {
        if dims == 0 || samples < 2 {
            return Err(SensitivityError::Design(format!(
                "a Saltelli design needs at least 1 input and 2 samples, got {dims} and {samples}"
            )));
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut draw = |n: usize| (0..n).map(|_| rng.random::<f64>()).collect::<Vec<f64>>();
        let a = draw(dims * samples);
        let b = draw(dims * samples);
        Ok(SaltelliDesign {
            dims,
            samples,
            a,
            b,
        })
    }

    /// d.
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// N.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Number of points, N (d + 2).
    pub fn len(&self) -> usize {
        self.samples * (self.dims + 2)
    }

    /// Always false (N >= 2).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Point `k` of `0..len()` into `out` (length d).
    pub fn point(&self, k: usize, out: &mut [f64]) {
        let (block, j) = (k / self.samples, k % self.samples);
        let d = self.dims;
        let row = j * d..(j + 1) * d;
        match block {
            0 => out.copy_from_slice(&self.a[row]),
            1 => out.copy_from_slice(&self.b[row]),
            _ => {
                let i = block - 2;
                out.copy_from_slice(&self.a[row]);
                out[i] = self.b[j * d + i];
            }
        }
    }
}

/// Monte-Carlo total-effect indices.
#[derive(Debug, Clone, PartialEq)]
pub struct JansenIndices {
    /// S_Ti per input.
    pub total: Vec<f64>,
    /// Standard error of each S_Ti from the spread of its N terms (Var(Y) taken as exact).
    pub standard_error: Vec<f64>,
    /// Mean of Y over A and B.
    pub mean: f64,
    /// Var(Y) over A and B.
    pub variance: f64,
    /// Var(Y) = 0: the indices are 0 by convention.
    pub zero_variance: bool,
}

/// Jansen's estimator from `y`, the outputs at the points of `design` in its order.
pub fn jansen_total_indices(
    design: &SaltelliDesign,
    y: &[f64],
) -> Result<JansenIndices, SensitivityError> {
    let (n, d) = (design.samples, design.dims);
    if y.len() != design.len() {
        return Err(SensitivityError::Design(format!(
            "{} outputs for a design of {} points",
            y.len(),
            design.len()
        )));
    }
    if let Some(v) = y.iter().find(|v| !v.is_finite()) {
        return Err(SensitivityError::Design(format!(
            "the QoI must be finite, got {v}"
        )));
    }
    let ab = &y[..2 * n];
    let mean = ab.iter().sum::<f64>() / (2 * n) as f64;
    let variance = ab.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (2 * n - 1) as f64;
    let scale = ab.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let zero_variance = variance <= 1e-24 * scale * scale;
    let (mut total, mut standard_error) = (vec![0.0; d], vec![0.0; d]);
    if !zero_variance {
        let fa = &y[..n];
        for i in 0..d {
            let fab = &y[(2 + i) * n..(3 + i) * n];
            let terms = fa.iter().zip(fab).map(|(a, b)| 0.5 * (a - b) * (a - b));
            let m = terms.clone().sum::<f64>() / n as f64;
            let s2 = terms.map(|t| (t - m) * (t - m)).sum::<f64>() / (n - 1) as f64;
            // Below 1e-12 the index is round-off: f(A) and f(AB_i) differ in their last bits.
            total[i] = if m / variance < 1e-12 {
                0.0
            } else {
                m / variance
            };
            standard_error[i] = (s2 / n as f64).sqrt() / variance;
        }
    }
    Ok(JansenIndices {
        total,
        standard_error,
        mean,
        variance,
        zero_variance,
    })
}

/// Total-effect indices of `f` over the unit cube [0, 1)^dims, N = `samples`.
pub fn monte_carlo_total_indices(
    dims: usize,
    samples: usize,
    seed: u64,
    mut f: impl FnMut(&[f64]) -> f64,
) -> Result<JansenIndices, SensitivityError> {
    let design = SaltelliDesign::new(dims, samples, seed)?;
    let mut x = vec![0.0; dims];
    let y: Vec<f64> = (0..design.len())
        .map(|k| {
            design.point(k, &mut x);
            f(&x)
        })
        .collect();
    jansen_total_indices(&design, &y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The Ishigami function, a = 7, b = 0.1, on [-pi, pi]^3, whose total indices are known:
    /// S_T1 = 0.5576, S_T2 = 0.4424, S_T3 = 0.2437 (S_T3 is all interaction with x1).
    #[test]
    fn jansen_recovers_the_ishigami_total_indices() {
        let ishigami = |u: &[f64]| {
            let x: Vec<f64> = u.iter().map(|v| PI * (2.0 * v - 1.0)).collect();
            x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
        };
        // N = 2^16: one standard error of S_T1 is about 0.004, so 0.02 is 5 of them (at N = 2^14
        // some seeds miss S_T1 by 0.021); a wrong estimator (first-order instead of total, a
        // missing 1/2) misses by 0.1 or more.
        let r = monte_carlo_total_indices(3, 1 << 16, 7, ishigami).unwrap();
        // The analytic values: V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2.
        let (a, b) = (7.0f64, 0.1f64);
        let v = a * a / 8.0 + b * PI.powi(4) / 5.0 + b * b * PI.powi(8) / 18.0 + 0.5;
        let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
        let v13 = 8.0 * b * b * PI.powi(8) / 225.0;
        let exact = [(v1 + v13) / v, a * a / 8.0 / v, v13 / v];
        assert!((exact[0] - 0.5576).abs() < 1e-4 && (exact[2] - 0.2437).abs() < 1e-4);
        assert!((r.variance / v - 1.0).abs() < 0.03, "{}", r.variance);
        for (i, &want) in exact.iter().enumerate() {
            assert!(
                (r.total[i] - want).abs() < 0.02,
                "S_T{} = {} vs {want}",
                i + 1,
                r.total[i]
            );
            assert!(r.standard_error[i] < 0.006);
        }
    }

    #[test]
    fn design_blocks_and_degenerate_cases() {
        let d = SaltelliDesign::new(2, 3, 1).unwrap();
        let (mut a, mut b, mut ab1) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        d.point(1, &mut a);
        d.point(4, &mut b);
        d.point(3 * 3 + 1, &mut ab1);
        assert_eq!(ab1, [a[0], b[1]]);
        assert_eq!(d.len(), 12);
        // A function of x1 alone: S_T2 = 0 exactly.
        let r = monte_carlo_total_indices(2, 64, 3, |x| x[0] * x[0]).unwrap();
        assert_eq!(r.total[1], 0.0);
        let r = monte_carlo_total_indices(2, 64, 3, |_| 2.0).unwrap();
        assert!(r.zero_variance && r.total == vec![0.0, 0.0]);
        assert!(SaltelliDesign::new(0, 10, 1).is_err());
        assert!(jansen_total_indices(&d, &[1.0; 5]).is_err());
    }
}
