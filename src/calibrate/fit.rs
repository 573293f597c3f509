//! Fitting C_F, C_k, C_d, C_b to measured t_br (paper section 4, (4.8)-(4.14)), and the rate
//! constant, Ad_eta,crit (4.15) and C_Theta (4.6) to the breakup-rate and granular-temperature
//! columns when they are present.
//!
//! ## Solver and why
//! The loss ([`super::loss`]) is piecewise smooth: the predicted t_br jumps to "no breakup" where
//! the oscillator's max y crosses 1 ((4.13)) and is flat outside the delayed window, so gradients
//! are unreliable and the loss can have several local minima. We therefore use argmin's
//! derivative-free Nelder-Mead simplex in log-coefficients (positivity for free, all coefficients
//! on one scale although C_k ~ 1e-4 and C_F ~ 1), started from the start point and the 2^k
//! corners one decade either side of it, inside a box three decades either side (flat directions
//! cannot wander off), keep the best, and polish it with restarts of a shrinking simplex. With at most 3 free coefficients and ~30 cases one
//! loss evaluation costs ~10 us, so the whole multi-start costs well under a second.
//!
//! ## Identifiability
//! In (4.8) C_F and C_b enter only as C_F/C_b, so t_br cannot tell them apart. Rather than
//! assume it, the fit detects it: the Jacobian J of the residuals with respect to the four
//! log-coefficients (central differences) is decomposed (SVD); a right singular vector whose
//! singular value is below `rank_tolerance` times the largest is a direction the data cannot see.
//! For each such direction one coefficient in it is fixed at its start value: one the user fixed
//! (`--fix`), else C_b (the paper's C_b = 1), else the largest component; the report says which,
//! and the combination (C_F/C_b) is reported with its uncertainty.
//!
//! ## Uncertainty
//! Linearised least squares at the optimum: cov(ln c) = s^2 (J^T J)^-1 with
//! s^2 = SSR/(n - p), J the residual Jacobian in the free log-coefficients; the 1-sigma
//! uncertainty of c is c sqrt(cov_ii). It is undefined (None) when n <= p or J^T J is singular.

use super::dataset::{DataRow, Outcome};
use super::loss::{Param, TbrLoss, row_case};
use crate::model::{Coefficients, Groups};
use argmin::core::{CostFunction, Error as ArgminError, Executor, State};
use argmin::solver::neldermead::NelderMead;
use nalgebra::{DMatrix, DVector};

/// Options of [`fit`].
#[derive(Debug, Clone)]
pub struct FitOptions {
    /// Start values, and the values of everything not fitted (default: the paper's).
    pub start: Coefficients,
    /// Coefficients held fixed, with their values (e.g. `--fix c_b=1`).
    pub fixed: Vec<(Param, f64)>,
    /// Half-width of the multi-start design, in decades (default 1): the start and the 2^k
    /// corners of the box start +- start_decades in the k free log-coefficients.
    pub start_decades: f64,
    /// How far beyond the multi-start corners the search may go, in decades (default 2).
    pub box_decades: f64,
    /// Nelder-Mead iterations per start (default 600).
    pub max_iters: u64,
    /// Relative singular value below which a Jacobian direction counts as unidentifiable (1e-6).
    pub rank_tolerance: f64,
    /// Fit the rate constant and Ad_eta,crit from the breakup_rate column when present (true).
    pub fit_rate: bool,
    /// Fit C_Theta from the granular_temperature column when present (true).
    pub fit_theta: bool,
    /// Place Ad_eta,instant between the instantaneous and the delayed cases when the data have
    /// both (true); otherwise the start value is kept.
    pub fit_instant: bool,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            start: Coefficients::default(),
            fixed: Vec::new(),
            start_decades: 1.0,
            box_decades: 2.0,
            max_iters: 600,
            rank_tolerance: 1e-6,
            fit_rate: true,
            fit_theta: true,
            fit_instant: true,
        }
    }
}

/// A direction of the coefficients that the data cannot see, and what was done about it.
#[derive(Debug, Clone, PartialEq)]
pub struct NullDirection {
    /// Components of the unit direction in (ln c_f, ln c_k, ln c_d, ln c_b), small ones dropped.
    pub components: Vec<(Param, f64)>,
    /// Relative singular value (singular value / largest).
    pub relative_singular_value: f64,
    /// The coefficient fixed because of it.
    pub fixed: Param,
    /// The full unit direction in (ln c_f, ln c_k, ln c_d, ln c_b).
    pub direction: [f64; 4],
}

/// The identifiability analysis of the t_br data.
#[derive(Debug, Clone, PartialEq)]
pub struct Identifiability {
    /// Singular values of the residual Jacobian w.r.t. (ln c_f, ln c_k, ln c_d, ln c_b), descending.
    pub singular_values: Vec<f64>,
    /// Directions the data cannot see.
    pub null_directions: Vec<NullDirection>,
    /// Directions that are seen but poorly (relative singular value below 1e-2), as components
    /// in (ln c_f, ln c_k, ln c_d, ln c_b) and the relative singular value.
    pub weak_directions: Vec<(Vec<(Param, f64)>, f64)>,
    /// A sentence for the user.
    pub message: String,
}

/// Per-case outcome of the fit.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseResidual {
    /// The row's label (or its 1-based row number).
    pub label: String,
    /// Ad_eta of the case.
    pub ad_eta: f64,
    /// Re_lambda of the case (the model's, from u_rms, eta and nu).
    pub re_lambda: f64,
    /// D/d_p.
    pub d_over_dp: f64,
    /// Measured t_br/tau_f (0, finite or inf).
    pub data_t_br_over_tau_f: f64,
    /// Fitted model t_br/tau_f.
    pub model_t_br_over_tau_f: f64,
    /// t^_model - t^_data of (A3).
    pub residual: f64,
}

/// Ad_eta,instant placed between the instantaneous and the delayed cases (section 4: the paper
/// reads 0.5 off its regime map, figure 10).
#[derive(Debug, Clone, PartialEq)]
pub struct InstantFit {
    /// The threshold: the geometric mean of the two neighbouring Ad_eta that separate the classes
    /// with the fewest misclassified cases.
    pub ad_eta_instant: f64,
    /// The largest instantaneous and the smallest delayed Ad_eta on either side of it.
    pub between: (f64, f64),
    /// Cases on the wrong side of it (an instantaneous case above, a delayed one below).
    pub misclassified: usize,
}

/// Ad_eta,instant from the outcome classes of `rows` (see [`InstantFit`]); None unless both
/// instantaneous and delayed cases are present. Rows that are not valid cases are skipped.
pub fn fit_instant(rows: &[DataRow]) -> Option<InstantFit> {
    // (Ad_eta, instantaneous?) of the instantaneous and delayed cases, by Ad_eta
    let mut pts: Vec<(f64, bool)> = rows
        .iter()
        .filter(|r| r.outcome() != Outcome::None)
        .filter_map(|r| {
            let case = row_case(r).ok()?;
            Some((
                Groups::new(&case).ad_eta,
                r.outcome() == Outcome::Instantaneous,
            ))
        })
        .filter(|p| p.0.is_finite() && p.0 > 0.0)
        .collect();
    if !pts.iter().any(|p| p.1) || pts.iter().all(|p| p.1) {
        return None;
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    // threshold between pts[k-1] and pts[k]: errors = delayed at or below + instantaneous above
    let mut best: Option<(usize, usize)> = None;
    for k in 1..pts.len() {
        if pts[k].0 == pts[k - 1].0 {
            continue;
        }
        let wrong =
            pts[..k].iter().filter(|p| !p.1).count() + pts[k..].iter().filter(|p| p.1).count();
        if best.is_none_or(|(_, w)| wrong < w) {
            best = Some((k, wrong));
        }
    }
    let (k, wrong) = best?;
    let (lo, hi) = (pts[k - 1].0, pts[k].0);
    Some(InstantFit {
        ad_eta_instant: (lo * hi).sqrt(),
        between: (lo, hi),
        misclassified: wrong,
    })
}

/// The fit of (4.15) to the breakup_rate column.
#[derive(Debug, Clone, PartialEq)]
pub struct RateFit {
    /// The rate constant (28 in the paper).
    pub rate_constant: f64,
    /// Its 1-sigma uncertainty.
    pub rate_constant_uncertainty: Option<f64>,
    /// Ad_eta,crit (1.8), None when the data do not determine it (then the start value is kept).
    pub ad_eta_crit: Option<f64>,
    /// Its 1-sigma uncertainty.
    pub ad_eta_crit_uncertainty: Option<f64>,
    /// Cases used.
    pub n_cases: usize,
}

/// The fit of (4.6) to the granular_temperature column.
#[derive(Debug, Clone, PartialEq)]
pub struct ThetaFit {
    /// C_Theta (0.2 in the paper).
    pub c_theta: f64,
    /// Its 1-sigma uncertainty (of the geometric mean).
    pub c_theta_uncertainty: Option<f64>,
    /// Cases used.
    pub n_cases: usize,
}

/// Everything a calibration found.
#[derive(Debug, Clone)]
pub struct FitReport {
    /// The fitted set (fixed and unfitted values from the start set).
    pub coefficients: Coefficients,
    /// 1-sigma uncertainties of the fitted t_br coefficients, by key ("c_f", ...).
    pub uncertainty: Vec<(Param, Option<f64>)>,
    /// C_F/C_b and its uncertainty.
    pub c_f_over_c_b: (f64, Option<f64>),
    /// The combinations that strongly over-damped data determine best, with uncertainties:
    /// `c_f_over_c_k_c_b` = C_F/(C_k C_b) (sets Ad_c of (4.11)) and `c_d_over_c_k` = C_d/C_k
    /// (sets the slow time scale 2/(t_d omega_0^2) of the over-damped approach).
    pub combinations: Vec<(&'static str, (f64, Option<f64>))>,
    /// Coefficients fixed (by the user or by the identifiability analysis) with their values.
    pub fixed: Vec<(Param, f64)>,
    /// The identifiability analysis.
    pub identifiability: Identifiability,
    /// Final loss (sum of squared (A3) residuals).
    pub loss: f64,
    /// Loss at the start coefficients.
    pub start_loss: f64,
    /// s_ref of (A3) (mean finite non-zero measured t_br/tau_f).
    pub s_ref: f64,
    /// Per-case residuals, in row order.
    pub residuals: Vec<CaseResidual>,
    /// Cases by outcome: instantaneous, delayed, none.
    pub counts: (usize, usize, usize),
    /// The rate fit, when the breakup_rate column has enough data.
    pub rate: Option<RateFit>,
    /// The C_Theta fit, when the granular_temperature column has data.
    pub theta: Option<ThetaFit>,
    /// Ad_eta,instant from the outcome classes, when the data have both kinds of case.
    pub instant: Option<InstantFit>,
    /// Loss evaluations spent.
    pub evaluations: usize,
}

impl FitReport {
    /// The uncertainty of one coefficient (None when fixed or undefined).
    pub fn uncertainty_of(&self, p: Param) -> Option<f64> {
        self.uncertainty
            .iter()
            .find(|(q, _)| *q == p)
            .and_then(|(_, u)| *u)
    }
}

/// Errors of a fit.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FitError {
    /// A row is not a valid G-TAB case.
    #[error("{0}")]
    BadRow(String),
    /// The data carry no information on t_br.
    #[error("{0}")]
    Uninformative(String),
    /// The start coefficients are invalid.
    #[error("start coefficients: {0}")]
    BadStart(String),
    /// The optimiser failed.
    #[error("optimiser: {0}")]
    Solver(String),
}

/// Refuses a dataset without a delayed row (0 < t_br < inf) when C_F, C_k, C_d or C_b is free:
/// instantaneous rows only bound Ad_eta,instant and no-breakup (or censored) rows only
/// Ad_eta,crit, so the oscillator's coefficients would drift to any value (an all-instantaneous
/// set gave C_F = 8e5 +- 7e8).
fn require_delayed_rows(rows: &[DataRow], opts: &FitOptions) -> Result<(), FitError> {
    use super::dataset::Outcome;
    let count = |o: Outcome| rows.iter().filter(|r| r.outcome() == o).count();
    let free = Param::ALL
        .into_iter()
        .any(|p| !opts.fixed.iter().any(|(q, _)| *q == p));
    if count(Outcome::Delayed) > 0 || !free {
        return Ok(());
    }
    let censored = rows
        .iter()
        .filter(|r| r.outcome() == Outcome::None && r.end_time.is_some())
        .count();
    Err(FitError::Uninformative(format!(
        "the dataset has no delayed row (0 < t_br < inf): {} instantaneous, {} no-breakup \
         ({censored} of them censored by end_time) of {} rows; these bound the regime \
         thresholds only, and C_F, C_k, C_d, C_b need cases that break after a delay: add \
         delayed cases, or fix the coefficients (--fix)",
        count(Outcome::Instantaneous),
        count(Outcome::None),
        rows.len()
    )))
}

/// Relative singular value below which a direction is reported as weakly determined.
const WEAK: f64 = 1e-2;

/// The t_br loss as a function of the free log-coefficients (argmin's problem adapter).
struct Problem<'a> {
    loss: &'a TbrLoss,
    base: Coefficients,
    free: &'a [Param],
    evals: std::cell::Cell<usize>,
    /// ln of the start values of the free coefficients (centre of the box).
    centre: Vec<f64>,
    /// Half-width of the box in ln units.
    box_ln: f64,
}

impl Problem<'_> {
    fn coefficients(&self, x: &[f64]) -> Coefficients {
        let mut c = self.base;
        for (p, &v) in self.free.iter().zip(x) {
            p.set(&mut c, v.exp());
        }
        c
    }
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Self::Param) -> Result<f64, ArgminError> {
        self.evals.set(self.evals.get() + 1);
        let c = self.coefficients(x);
        // Box: within `box_ln` of the start in every log-coefficient (outside, a huge cost that
        // the simplex rejects), so that flat directions cannot wander to absurd values.
        let outside = x
            .iter()
            .zip(&self.centre)
            .any(|(v, c)| !v.is_finite() || (v - c).abs() > self.box_ln);
        if outside {
            return Ok(1e300);
        }
        Ok(self.loss.cost(&c))
    }
}

fn nelder_mead(
    problem: &Problem<'_>,
    x0: &[f64],
    step: f64,
    iters: u64,
) -> Result<(Vec<f64>, f64), FitError> {
    let mut simplex = vec![x0.to_vec()];
    for i in 0..x0.len() {
        let mut v = x0.to_vec();
        v[i] += step;
        simplex.push(v);
    }
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-16)
        .map_err(|e| FitError::Solver(e.to_string()))?;
    let res = Executor::new(ProblemRef(problem), solver)
        .configure(|s| s.max_iters(iters))
        .run()
        .map_err(|e| FitError::Solver(e.to_string()))?;
    let state = res.state();
    let best = state
        .get_best_param()
        .cloned()
        .unwrap_or_else(|| x0.to_vec());
    Ok((best, state.get_best_cost()))
}

/// argmin takes the problem by value; this borrows it.
struct ProblemRef<'a, 'b>(&'a Problem<'b>);

impl CostFunction for ProblemRef<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Self::Param) -> Result<f64, ArgminError> {
        self.0.cost(x)
    }
}

/// Residual Jacobian w.r.t. the log of `params` at `c`, by central differences (step h in ln c).
fn jacobian(loss: &TbrLoss, c: &Coefficients, params: &[Param], h: f64) -> DMatrix<f64> {
    let n = loss.len();
    let mut j = DMatrix::zeros(n, params.len());
    let mut rp = vec![0.0; n];
    let mut rm = vec![0.0; n];
    for (k, p) in params.iter().enumerate() {
        let v = p.get(c);
        let mut cp = *c;
        p.set(&mut cp, v * h.exp());
        let mut cm = *c;
        p.set(&mut cm, v * (-h).exp());
        loss.residuals_into(&cp, &mut rp);
        loss.residuals_into(&cm, &mut rm);
        for i in 0..n {
            j[(i, k)] = (rp[i] - rm[i]) / (2.0 * h);
        }
    }
    j
}

/// Identifiability of (ln c_f, ln c_k, ln c_d, ln c_b) from the t_br data at `c`.
fn analyse(
    loss: &TbrLoss,
    c: &Coefficients,
    fix_values: &Coefficients,
    tol: f64,
    user_fixed: &[(Param, f64)],
) -> Result<Identifiability, FitError> {
    let j = jacobian(loss, c, &Param::ALL, 1e-4);
    // Eigen-decomposition of J^T J (4 x 4): eigenvalues are the squared singular values of J and
    // its eigenvectors the right singular vectors, also when there are fewer than 4 cases.
    let eig = (j.transpose() * &j).symmetric_eigen();
    let mut order: Vec<usize> = (0..4).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let sv: Vec<f64> = order
        .iter()
        .map(|&i| eig.eigenvalues[i].max(0.0).sqrt())
        .collect();
    let smax = sv.first().copied().unwrap_or(0.0);
    if smax.is_nan() || smax <= 0.0 {
        return Err(FitError::Uninformative(
            "no case constrains the coefficients: at the best coefficients found every predicted t_br is insensitive to C_F, C_k, C_d and C_b (all cases outside the delayed window between Ad_eta,instant and Ad_eta,crit, or the oscillator never breaks); add delayed cases or start elsewhere (--start)".into(),
        ));
    }
    let mut nulls: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut weak = Vec::new();
    for (&i, &s) in order.iter().zip(&sv) {
        if s >= tol * smax && s < WEAK * smax {
            let comps: Vec<(Param, f64)> = Param::ALL
                .iter()
                .map(|&p| (p, eig.eigenvectors[(p as usize, i)]))
                .filter(|(_, x)| x.abs() > 0.05)
                .collect();
            weak.push((comps, s / smax));
        }
        if s < tol * smax {
            let mut v: Vec<f64> = (0..4).map(|r| eig.eigenvectors[(r, i)]).collect();
            // Sign convention: the largest component positive.
            let big = v
                .iter()
                .copied()
                .fold(0.0f64, |a, x| if x.abs() > a.abs() { x } else { a });
            if big < 0.0 {
                v.iter_mut().for_each(|x| *x = -*x);
            }
            nulls.push((v, s / smax));
        }
    }
    let nulls = canonical_null_basis(nulls);
    let user: Vec<Param> = user_fixed.iter().map(|(p, _)| *p).collect();
    // Each null direction gets its own coefficient to fix: a user-fixed one in it if any is
    // still unused, else C_b, else its largest free component.
    let mut used: Vec<Param> = Vec::new();
    let mut out = Vec::new();
    for (v, rel) in nulls {
        let comps: Vec<(Param, f64)> = Param::ALL
            .iter()
            .zip(&v)
            .filter(|(_, x)| x.abs() > 0.05)
            .map(|(p, &x)| (*p, x))
            .collect();
        let involved = |p: Param| comps.iter().any(|(q, x)| *q == p && x.abs() > 0.2);
        let choice = if let Some(p) = user
            .iter()
            .copied()
            .find(|&p| involved(p) && !used.contains(&p))
        {
            p
        } else if involved(Param::CB) && !used.contains(&Param::CB) && !user.contains(&Param::CB) {
            Param::CB
        } else {
            Param::ALL
                .iter()
                .zip(&v)
                .filter(|(p, _)| !used.contains(p) && !user.contains(p))
                .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
                .map(|(p, _)| *p)
                .unwrap_or(Param::CB)
        };
        used.push(choice);
        out.push(NullDirection {
            components: comps,
            relative_singular_value: rel,
            fixed: choice,
            direction: [v[0], v[1], v[2], v[3]],
        });
    }
    let message = if out.is_empty() {
        format!(
            "all four coefficients are identifiable from these data (singular values {})",
            fmt_list(&sv)
        )
    } else {
        let parts: Vec<String> = out
            .iter()
            .map(|d| {
                let comps: Vec<String> = d
                    .components
                    .iter()
                    .map(|(p, x)| format!("{:+.3} ln {}", x, p.name()))
                    .collect();
                let what = if is_cf_cb(d) {
                    "C_F and C_b enter t_br only as C_F/C_b (4.8)".to_string()
                } else {
                    "the data do not determine a further combination (at its start value)".to_string()
                };
                format!(
                    "{what}: the Jacobian is blind to [{}] (relative singular value {:.1e}), so {} is fixed at {}",
                    comps.join(", "),
                    d.relative_singular_value,
                    d.fixed.name(),
                    fmt_g(
                        user_fixed
                            .iter()
                            .find(|(p, _)| *p == d.fixed)
                            .map(|(_, v)| *v)
                            .unwrap_or(d.fixed.get(fix_values))
                    )
                )
            })
            .collect();
        parts.join("; ")
    };
    let mut message = message;
    for (comps, rel) in &weak {
        let c: Vec<String> = comps
            .iter()
            .map(|(p, x)| format!("{:+.3} ln {}", x, p.name()))
            .collect();
        message.push_str(&format!(
            "; weakly determined: [{}] (relative singular value {:.1e}): the individual coefficients along it are uncertain, see the combinations",
            c.join(", "),
            rel
        ));
    }
    Ok(Identifiability {
        singular_values: sv,
        null_directions: out,
        weak_directions: weak,
        message,
    })
}

/// If ln c_f + ln c_b (the structural C_F/C_b degeneracy of (4.8)) lies in the null space,
/// makes it the first basis vector and orthogonalises the others against it, so that the report
/// names it and the remaining directions separately.
fn canonical_null_basis(nulls: Vec<(Vec<f64>, f64)>) -> Vec<(Vec<f64>, f64)> {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let e = [h, 0.0, 0.0, h];
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let proj: f64 = nulls.iter().map(|(v, _)| dot(v, &e).powi(2)).sum();
    if nulls.is_empty() || proj < 0.99 {
        return nulls;
    }
    // Relative singular value of e: sum of the basis values weighted by e's projections.
    let rel_e = nulls
        .iter()
        .map(|(v, r)| dot(v, &e).powi(2) * r)
        .sum::<f64>();
    let mut out: Vec<(Vec<f64>, f64)> = vec![(e.to_vec(), rel_e)];
    for (v, r) in nulls {
        let mut w = v.clone();
        for (u, _) in &out {
            let d = dot(&w, u);
            for (wi, ui) in w.iter_mut().zip(u) {
                *wi -= d * ui;
            }
        }
        let norm = dot(&w, &w).sqrt();
        if norm > 0.3 {
            w.iter_mut().for_each(|x| *x /= norm);
            let big = w
                .iter()
                .copied()
                .fold(0.0f64, |a, x| if x.abs() > a.abs() { x } else { a });
            if big < 0.0 {
                w.iter_mut().for_each(|x| *x = -*x);
            }
            out.push((w, r));
        }
    }
    out
}

fn is_cf_cb(d: &NullDirection) -> bool {
    let get = |p: Param| {
        d.components
            .iter()
            .find(|(q, _)| *q == p)
            .map_or(0.0, |(_, x)| *x)
    };
    (get(Param::CF) - get(Param::CB)).abs() < 0.05 && get(Param::CF).abs() > 0.6
}

fn fmt_g(v: f64) -> String {
    format!("{v}")
}

fn fmt_list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.3e}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Fits (4.15) to the rows with a positive breakup_rate: N_dot tau_p = K Re_D - (K/A) Re_D Ad_eta,
/// linear in (K, K/A), by least squares on relative errors.
pub fn fit_rate(rows: &[DataRow], start: &Coefficients) -> Option<RateFit> {
    let mut x = Vec::new();
    let mut y = Vec::new();
    for r in rows {
        let (Some(rate), Ok(case)) = (r.breakup_rate, row_case(r)) else {
            continue;
        };
        if (rate.is_nan() || rate <= 0.0) || r.outcome() == Outcome::None {
            continue;
        }
        let g = Groups::new(&case);
        let target = rate * g.tau_p;
        // Relative least squares: divide each equation by its target.
        x.push([g.re_d / target, -g.re_d * g.ad_eta / target]);
        y.push(1.0);
    }
    let n = y.len();
    if n == 0 {
        return None;
    }
    let a = DMatrix::from_fn(n, 2, |i, k| x[i][k]);
    let b = DVector::from_vec(y);
    let spread = {
        let ad: Vec<f64> = x.iter().map(|r| -r[1] / r[0]).collect();
        let lo = ad.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = ad.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        hi - lo
    };
    let two = n >= 2 && spread > 1e-3;
    if two {
        let ata = a.transpose() * &a;
        if let Some(inv) = ata.clone().try_inverse() {
            let sol = &inv * a.transpose() * &b;
            let (k, kb) = (sol[0], sol[1]);
            if k > 0.0 && kb > 0.0 {
                let res = &a * &sol - &b;
                let (uk, ua) = if n > 2 {
                    let s2 = res.norm_squared() / (n - 2) as f64;
                    let cov = inv * s2;
                    let crit = k / kb;
                    let var_ln = cov[(0, 0)] / (k * k) + cov[(1, 1)] / (kb * kb)
                        - 2.0 * cov[(0, 1)] / (k * kb);
                    (
                        Some(cov[(0, 0)].max(0.0).sqrt()),
                        Some(crit * var_ln.max(0.0).sqrt()),
                    )
                } else {
                    (None, None)
                };
                return Some(RateFit {
                    rate_constant: k,
                    rate_constant_uncertainty: uk,
                    ad_eta_crit: Some(k / kb),
                    ad_eta_crit_uncertainty: ua,
                    n_cases: n,
                });
            }
        }
    }
    // Ad_eta,crit not determined: fit K alone with the start Ad_eta,crit.
    let crit = start.ad_eta_crit;
    let col: Vec<f64> = x.iter().map(|r| r[0] + r[1] / crit).collect();
    let num: f64 = col.iter().sum();
    let den: f64 = col.iter().map(|c| c * c).sum();
    if den.is_nan() || den <= 0.0 {
        return None;
    }
    let k = num / den;
    let unc = (n > 1).then(|| {
        let ssr: f64 = col.iter().map(|c| (k * c - 1.0).powi(2)).sum();
        (ssr / (n - 1) as f64 / den).sqrt()
    });
    (k > 0.0).then_some(RateFit {
        rate_constant: k,
        rate_constant_uncertainty: unc,
        ad_eta_crit: None,
        ad_eta_crit_uncertainty: None,
        n_cases: n,
    })
}

/// Fits C_Theta of (4.6), Theta = C_Theta Re_D^-1 (Gamma d_p)^2 with Gamma = u_rms/D, as the
/// geometric mean of Theta Re_D/(Gamma d_p)^2 over the rows that give Theta.
pub fn fit_theta(rows: &[DataRow]) -> Option<ThetaFit> {
    let mut logs = Vec::new();
    for r in rows {
        let Some(theta) = r.granular_temperature else {
            continue;
        };
        if theta.is_nan() || theta <= 0.0 {
            continue;
        }
        let re_d = r.u_rms * r.aggregate_diameter / r.kinematic_viscosity;
        let shear = r.u_rms / r.aggregate_diameter * r.particle_diameter;
        logs.push((theta * re_d / (shear * shear)).ln());
    }
    let n = logs.len();
    if n == 0 {
        return None;
    }
    let mean = logs.iter().sum::<f64>() / n as f64;
    let c = mean.exp();
    let unc = (n > 1).then(|| {
        let var = logs.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        c * (var / n as f64).sqrt()
    });
    Some(ThetaFit {
        c_theta: c,
        c_theta_uncertainty: unc,
        n_cases: n,
    })
}

/// Calibrates the coefficients against a dataset (see the module docs for the method).
pub fn fit(rows: &[DataRow], opts: &FitOptions) -> Result<FitReport, FitError> {
    require_delayed_rows(rows, opts)?;
    let mut base = opts.start;
    for (p, v) in &opts.fixed {
        p.set(&mut base, *v);
    }
    base.validate()
        .map_err(|e| FitError::BadStart(e.to_string()))?;
    let (theta, rate, instant) = closure_fits(rows, opts, &mut base);
    let loss = TbrLoss::new(rows).map_err(FitError::BadRow)?;
    let start_loss = loss.cost(&base);
    let box_ln = (opts.start_decades + opts.box_decades) * std::f64::consts::LN_10;
    let (mut at, global_evals) = global_search(&loss, &base, opts, start_loss, box_ln)?;
    // Identifiability at the global optimum; move along each blind direction until its chosen
    // coefficient takes its fixed value (the loss does not change along an exact null direction).
    let ident = analyse(&loss, &at, &base, opts.rank_tolerance, &opts.fixed)?;
    let fixed = fix_blind_directions(&ident, &mut at, &base, opts);
    let free: Vec<Param> = Param::ALL
        .into_iter()
        .filter(|p| !fixed.iter().any(|(q, _)| q == p))
        .collect();
    let problem = Problem {
        loss: &loss,
        base: at,
        free: &free,
        evals: std::cell::Cell::new(global_evals),
        centre: free.iter().map(|p| p.get(&base).ln()).collect(),
        box_ln,
    };
    let x1: Vec<f64> = free.iter().map(|p| p.get(&at).ln()).collect();
    let mut best = (x1.clone(), loss.cost(&at));
    if !free.is_empty() {
        // Polish: restart the simplex around the best point, smaller each time.
        for step in [0.3, 0.05, 0.01, 0.002] {
            let c = nelder_mead(&problem, &best.0, step, opts.max_iters)?;
            if c.1 <= best.1 {
                best = c;
            }
        }
    }
    let coefficients = problem.coefficients(&best.0);
    let (uncertainty, c_f_over_c_b, combinations) =
        uncertainties(&loss, &coefficients, &free, best.1);
    let (residuals, counts) = case_residuals(rows, &loss, &coefficients);
    Ok(FitReport {
        coefficients,
        uncertainty,
        c_f_over_c_b,
        combinations,
        fixed,
        identifiability: ident,
        loss: best.1,
        start_loss,
        s_ref: loss.s_ref,
        residuals,
        counts,
        rate,
        theta,
        instant,
        evaluations: problem.evals.get(),
    })
}

/// The closure and rate coefficients, fitted first (C_Theta changes the damping of the t_br
/// fit and Ad_eta,crit its regime window), written into `base`.
fn closure_fits(
    rows: &[DataRow],
    opts: &FitOptions,
    base: &mut Coefficients,
) -> (Option<ThetaFit>, Option<RateFit>, Option<InstantFit>) {
    // Closure and rate coefficients first: C_Theta changes the damping of the t_br fit and
    // Ad_eta,crit its regime window.
    let theta = if opts.fit_theta {
        fit_theta(rows)
    } else {
        None
    };
    if let Some(t) = &theta {
        base.c_theta = t.c_theta;
    }
    let rate = if opts.fit_rate {
        fit_rate(rows, base)
    } else {
        None
    };
    if let Some(r) = &rate {
        base.rate_constant = r.rate_constant;
        if let Some(a) = r.ad_eta_crit
            && a > base.ad_eta_instant
        {
            base.ad_eta_crit = a;
        }
    }
    let instant = if opts.fit_instant {
        fit_instant(rows).filter(|f| f.ad_eta_instant < base.ad_eta_crit)
    } else {
        None
    };
    if let Some(f) = &instant {
        base.ad_eta_instant = f.ad_eta_instant;
    }
    (theta, rate, instant)
}

/// The global stage: multi-start Nelder-Mead over every coefficient the user did not fix (a
/// simplex does not mind the degenerate C_F/C_b direction; it only drifts along it), from
/// `base` and the corners `start_decades` away; returns the best point and the evaluations.
fn global_search(
    loss: &TbrLoss,
    base: &Coefficients,
    opts: &FitOptions,
    start_loss: f64,
    box_ln: f64,
) -> Result<(Coefficients, usize), FitError> {
    let base = *base;
    let evals = std::cell::Cell::new(0);
    let global_free: Vec<Param> = Param::ALL
        .into_iter()
        .filter(|p| !opts.fixed.iter().any(|(q, _)| q == p))
        .collect();
    let mut at = base;
    if !global_free.is_empty() {
        let problem = Problem {
            loss,
            base,
            free: &global_free,
            evals: std::cell::Cell::new(0),
            centre: global_free.iter().map(|p| p.get(&base).ln()).collect(),
            box_ln,
        };
        let x0: Vec<f64> = global_free.iter().map(|p| p.get(&base).ln()).collect();
        let mut best = (x0.clone(), start_loss);
        let k = global_free.len();
        let mut starts = vec![x0.clone()];
        for m in 0..(1usize << k) {
            starts.push(
                x0.iter()
                    .enumerate()
                    .map(|(i, &v)| {
                        let sign = if m >> i & 1 == 1 { 1.0 } else { -1.0 };
                        v + sign * opts.start_decades * std::f64::consts::LN_10
                    })
                    .collect(),
            );
        }
        for x in &starts {
            let c = nelder_mead(&problem, x, 0.7, opts.max_iters)?;
            if c.1 < best.1 {
                best = c;
            }
        }
        at = problem.coefficients(&best.0);
        evals.set(problem.evals.get());
    }
    Ok((at, evals.get()))
}

/// Moves `at` along all blind directions at once so that every chosen coefficient takes its
/// fixed value (solving sum_j t_j v_j[p_i] = ln(value_i) - x[p_i]) and returns the fixed
/// coefficients: the user's and one per blind direction.
fn fix_blind_directions(
    ident: &Identifiability,
    at: &mut Coefficients,
    base: &Coefficients,
    opts: &FitOptions,
) -> Vec<(Param, f64)> {
    let mut fixed: Vec<(Param, f64)> = opts.fixed.clone();
    let mut x_at: [f64; 4] = [0.0; 4];
    for (k, p) in Param::ALL.iter().enumerate() {
        x_at[k] = p.get(at).ln();
    }
    // Move along all blind directions at once so that every chosen coefficient takes its fixed
    // value: solve sum_j t_j v_j[p_i] = ln(value_i) - x[p_i].
    let m = ident.null_directions.len();
    if m > 0 {
        let pos = |p: Param| Param::ALL.iter().position(|&q| q == p).unwrap_or(3);
        let a = DMatrix::from_fn(m, m, |i, j| {
            ident.null_directions[j].direction[pos(ident.null_directions[i].fixed)]
        });
        let b = DVector::from_fn(m, |i, _| {
            let p = ident.null_directions[i].fixed;
            let value = opts
                .fixed
                .iter()
                .find(|(q, _)| *q == p)
                .map_or(p.get(base), |(_, v)| *v);
            value.ln() - x_at[pos(p)]
        });
        if let Some(t) = a.lu().solve(&b) {
            for (j, d) in ident.null_directions.iter().enumerate() {
                for (x, v) in x_at.iter_mut().zip(&d.direction) {
                    *x += t[j] * v;
                }
            }
        }
    }
    for d in &ident.null_directions {
        if !fixed.iter().any(|(p, _)| *p == d.fixed) {
            fixed.push((d.fixed, d.fixed.get(base)));
        }
    }
    for (k, p) in Param::ALL.iter().enumerate() {
        p.set(at, x_at[k].exp());
    }
    for (p, v) in &fixed {
        p.set(at, *v);
    }
    fixed
}

/// The free coefficients' uncertainties from the Jacobian at the optimum (loss `best_loss`),
/// and those of C_F/C_b and the other identifiable combinations.
#[allow(clippy::type_complexity)]
fn uncertainties(
    loss: &TbrLoss,
    coefficients: &Coefficients,
    free: &[Param],
    best_loss: f64,
) -> (
    Vec<(Param, Option<f64>)>,
    (f64, Option<f64>),
    Vec<(&'static str, (f64, Option<f64>))>,
) {
    let n = loss.len();
    let p = free.len();
    // Uncertainty from the Jacobian at the optimum.
    let mut uncertainty: Vec<(Param, Option<f64>)> = Vec::new();
    let mut cov_ln: Option<DMatrix<f64>> = None;
    if p > 0 {
        let j = jacobian(loss, coefficients, free, 1e-4);
        let jtj = j.transpose() * &j;
        if n > p
            && let Some(inv) = jtj.try_inverse()
        {
            let s2 = best_loss / (n - p) as f64;
            cov_ln = Some(inv * s2);
        }
        for (k, q) in free.iter().enumerate() {
            let u = cov_ln
                .as_ref()
                .map(|c| q.get(coefficients) * c[(k, k)].max(0.0).sqrt());
            uncertainty.push((*q, u));
        }
    }
    let combo = |terms: &[(Param, f64)]| -> (f64, Option<f64>) {
        let value = terms
            .iter()
            .map(|(p, e)| p.get(coefficients).powf(*e))
            .product::<f64>();
        let unc = cov_ln.as_ref().map(|c| {
            let a: Vec<f64> = free
                .iter()
                .map(|f| terms.iter().filter(|(p, _)| p == f).map(|(_, e)| e).sum())
                .collect();
            let mut var = 0.0;
            for (i, ai) in a.iter().enumerate() {
                for (k, ak) in a.iter().enumerate() {
                    var += ai * c[(i, k)] * ak;
                }
            }
            value * var.max(0.0).sqrt()
        });
        (value, unc)
    };
    let c_f_over_c_b = combo(&[(Param::CF, 1.0), (Param::CB, -1.0)]);
    let combinations = vec![
        (
            "c_f_over_c_k_c_b",
            combo(&[(Param::CF, 1.0), (Param::CK, -1.0), (Param::CB, -1.0)]),
        ),
        (
            "c_d_over_c_k",
            combo(&[(Param::CD, 1.0), (Param::CK, -1.0)]),
        ),
    ];
    (uncertainty, c_f_over_c_b, combinations)
}

/// Each row's residual at `coefficients` and the counts of instantaneous, delayed and no
/// breakup rows.
fn case_residuals(
    rows: &[DataRow],
    loss: &TbrLoss,
    coefficients: &Coefficients,
) -> (Vec<CaseResidual>, (usize, usize, usize)) {
    let mut counts = (0, 0, 0);
    let residual_values = loss.residuals(coefficients);
    let residuals: Vec<CaseResidual> = rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            match r.outcome() {
                Outcome::Instantaneous => counts.0 += 1,
                Outcome::Delayed => counts.1 += 1,
                Outcome::None => counts.2 += 1,
            }
            let g = Groups::new(&loss.cases[i]);
            CaseResidual {
                label: r.label.clone().unwrap_or_else(|| format!("row {}", i + 1)),
                ad_eta: g.ad_eta,
                re_lambda: g.re_lambda,
                d_over_dp: r.aggregate_diameter / r.particle_diameter,
                data_t_br_over_tau_f: loss.data[i],
                model_t_br_over_tau_f: loss.model_s(i, coefficients),
                residual: residual_values[i],
            }
        })
        .collect();
    (residuals, counts)
}
