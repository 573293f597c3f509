//! The figures of the paper's section 3-4 made from a dataset and a coefficient set, and from
//! `gtab simulate`'s timeseries.csv:
//!
//! * [`breakup_time`]: t_br/tau_f against Ad_eta with the fitted G-TAB curves and the regime
//!   lines Ad_eta,instant and Ad_eta,crit (figure 10);
//! * [`parity`]: predicted against measured t_br/tau_f;
//! * [`regime_map`]: gamma/eta against rho_p u_rms^2 with the line Ad_eta = Ad_eta,crit (figure 8);
//! * [`breakup_rate`]: dN_c/dt tau_p against Re_D (1 - Ad_eta/Ad_eta,crit) with (4.15) (figure 9);
//! * [`history`]: N_c(t) and R_g(t)/d_p against t/tau_f (figure 6).
//!
//! Symbols follow the paper: a shape per Re_lambda (square 30, circle 43, triangle 64, plus other
//! values), filled for D/d_p <= 15 and hollow above, crosses for no breakup. Rows of one
//! condition measured more than once (an ensemble) are drawn as their mean with a 1-sigma error
//! bar (the sample standard deviation); the fitted curves carry the 1-sigma band of the fit
//! ([`Sigma`]). Every title says where the data came from ([`DataSource`]).

use super::chart::{Chart, Curve, Dash, Marker, PALETTE_SIZE, PlotError, Series, render};
use crate::calibrate::dataset::{DataRow, Outcome};
use crate::calibrate::loss::row_case;
use crate::model::{Case, Coefficients, Groups, Particle, predict};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A row with its model case and groups.
struct Point<'a> {
    row: &'a DataRow,
    case: Case,
    g: Groups,
}

fn points(rows: &[DataRow]) -> Vec<Point<'_>> {
    rows.iter()
        .filter_map(|row| {
            let case = row_case(row).ok()?;
            let g = Groups::new(&case);
            Some(Point { row, case, g })
        })
        .collect()
}

/// The paper's nominal Re_lambda (table 1), to which the nearest measured value within a factor
/// [`NOMINAL_RE_LAMBDA_FACTOR`] is assigned: a campaign at one forcing gives Re_lambda scattered
/// by a few per cent from case to case, and a flow made at table 1's dissipation in this box
/// settles below table 1's Re_lambda (22-23 for the nominal 30, 37-40 for 43, 54-58 for 64).
const NOMINAL_RE_LAMBDA: [f64; 3] = [30.0, 43.0, 64.0];

/// How far (as a ratio either way) a measured Re_lambda may lie from its nominal value.
const NOMINAL_RE_LAMBDA_FACTOR: f64 = 1.4;

/// Group key: (Re_lambda, the nearest nominal value within the factor or else rounded; D/d_p
/// rounded).
fn group_key(p: &Point<'_>) -> (i64, i64) {
    let re = p.row.re_lambda.unwrap_or(p.g.re_lambda);
    (
        nominal_re_lambda(re).round() as i64,
        (p.row.aggregate_diameter / p.row.particle_diameter).round() as i64,
    )
}

/// The nominal Re_lambda a measured one is drawn under (see [`NOMINAL_RE_LAMBDA`]).
fn nominal_re_lambda(re: f64) -> f64 {
    let distance = |n: f64| (re / n).ln().abs();
    NOMINAL_RE_LAMBDA
        .into_iter()
        .min_by(|a, b| distance(*a).total_cmp(&distance(*b)))
        .filter(|n| distance(*n) < NOMINAL_RE_LAMBDA_FACTOR.ln())
        .unwrap_or(re)
}

fn marker_for(re: i64, d_over_dp: i64) -> (Marker, usize) {
    let small = d_over_dp <= 15;
    match re {
        28..=35 => (
            if small {
                Marker::Square
            } else {
                Marker::HollowSquare
            },
            0,
        ),
        38..=50 => (
            if small {
                Marker::Circle
            } else {
                Marker::HollowCircle
            },
            1,
        ),
        58..=70 => (
            if small {
                Marker::Triangle
            } else {
                Marker::HollowCircle
            },
            2,
        ),
        _ => (
            if small {
                Marker::Plus
            } else {
                Marker::HollowSquare
            },
            4,
        ),
    }
}

fn group_label(re: i64, d: i64) -> String {
    format!("Re_{{λ}} ≈ {re}, D/d_{{p}} = {d}")
}

/// Where a dataset's t_br come from, for the figure titles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DataSource {
    /// Euler-Lagrange DNS runs (`gtab sweep` of coupled cases).
    Dns,
    /// Synthetic: the G-TAB model itself with scatter playing the DNS.
    Synthetic,
    /// Not known: the titles say "data".
    #[default]
    Unspecified,
}

impl DataSource {
    /// From the rows: DNS when a row has an observation window `end_time` (which only a
    /// coupled run writes), else unspecified.
    pub fn from_rows(rows: &[DataRow]) -> Self {
        if rows.iter().any(|r| r.end_time.is_some()) {
            DataSource::Dns
        } else {
            DataSource::Unspecified
        }
    }

    fn title(self, what: &str) -> String {
        match self {
            DataSource::Dns => format!("{what}: DNS"),
            DataSource::Synthetic => format!("{what}: synthetic data (G-TAB with scatter)"),
            DataSource::Unspecified => what.to_string(),
        }
    }

    fn data(self) -> &'static str {
        match self {
            DataSource::Dns => "DNS",
            DataSource::Synthetic => "synthetic",
            DataSource::Unspecified => "data",
        }
    }
}

/// 1-sigma uncertainties of a fit (the `[fit.uncertainty]` table of FIT.toml); None = unknown.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sigma {
    /// Of C_F/(C_k C_b).
    pub c_f_over_c_k_c_b: Option<f64>,
    /// Of C_d/C_k.
    pub c_d_over_c_k: Option<f64>,
    /// Of the rate constant of (4.15).
    pub rate_constant: Option<f64>,
}

impl Sigma {
    /// From `key_uncertainty` entries of a fit report's JSON (`FitReport::to_json`).
    pub fn from_json(j: &serde_json::Value) -> Self {
        let get = |k: &str| j.get(format!("{k}_uncertainty")).and_then(|v| v.as_f64());
        Sigma {
            c_f_over_c_k_c_b: get("c_f_over_c_k_c_b"),
            c_d_over_c_k: get("c_d_over_c_k"),
            rate_constant: get("rate_constant"),
        }
    }

    /// From the `[fit.uncertainty]` table of a FIT.toml; all None when it has none (e.g. a
    /// coefficient file written by hand).
    pub fn from_toml(text: &str) -> Self {
        let Ok(t) = text.parse::<toml::Table>() else {
            return Sigma::default();
        };
        let u = t
            .get("fit")
            .and_then(|f| f.get("uncertainty"))
            .and_then(|u| u.as_table());
        let get = |k: &str| {
            u.and_then(|u| u.get(k))
                .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
        };
        Sigma {
            c_f_over_c_k_c_b: get("c_f_over_c_k_c_b"),
            c_d_over_c_k: get("c_d_over_c_k"),
            rate_constant: get("rate_constant"),
        }
    }
}

/// What the dataset figures need besides the rows and the coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FigureContext {
    /// Where the data came from.
    pub source: DataSource,
    /// The fit's 1-sigma, for the bands.
    pub sigma: Sigma,
}

/// Points of one condition measured more than once merged into their mean with the sample
/// standard deviation; single points keep a 0 error. Conditions are equal when x agrees to 1e-9.
fn ensemble(mut pts: Vec<(f64, f64)>) -> (Vec<(f64, f64)>, Vec<f64>) {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let mut i = 0;
    while i < pts.len() {
        let mut j = i + 1;
        while j < pts.len() && (pts[j].0 - pts[i].0).abs() <= 1e-9 * pts[i].0.abs().max(1e-300) {
            j += 1;
        }
        let g = &pts[i..j];
        let n = g.len() as f64;
        let my = g.iter().map(|p| p.1).sum::<f64>() / n;
        let sd = if g.len() > 1 {
            (g.iter().map(|p| (p.1 - my).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        out.push((pts[i].0, my));
        err.push(sd);
        i = j;
    }
    (out, err)
}

/// The case of `p` with the Hamaker constant that gives turbulent adhesion number `ad_eta`.
fn case_at_ad_eta(p: &Point<'_>, ad_eta: f64) -> Option<Case> {
    let t = p.case.turbulence();
    let delta = p.case.options().surface_energy_distance;
    let gamma = ad_eta * p.case.particle().density * t.u_rms * t.u_rms * t.eta;
    let hamaker = gamma * 24.0 * std::f64::consts::PI * delta * delta;
    let part = Particle {
        hamaker,
        ..*p.case.particle()
    };
    Case::with_options(
        part,
        crate::model::Aggregate {
            diameter: p.case.aggregate_diameter(),
            solid_fraction: Some(p.case.solid_fraction()),
            max_solid_fraction: Some(p.case.max_solid_fraction()),
            particles: None,
        },
        *p.case.fluid(),
        *t,
        *p.case.options(),
    )
    .ok()
}

/// t_br/tau_f of `case` for coefficients `c` with C_F and C_d scaled by (1 + `f_cf`) and
/// (1 + `f_cd`): the first changes only C_F/(C_k C_b), the second only C_d/C_k.
fn t_scaled(case: &Case, c: &Coefficients, f_cf: f64, f_cd: f64) -> Option<f64> {
    let c2 = Coefficients {
        c_f: c.c_f * (1.0 + f_cf),
        c_d: c.c_d * (1.0 + f_cd),
        ..*c
    };
    predict(case, &c2).t_br_over_tau_f
}

/// The 1-sigma half-width of t_br/tau_f from the fit's uncertainties of its two determined
/// combinations (first-order propagation, correlations neglected).
fn t_sigma(case: &Case, c: &Coefficients, t: f64, s: &Sigma) -> Option<f64> {
    let a = c.c_f / (c.c_k * c.c_b);
    let b = c.c_d / c.c_k;
    let mut var = 0.0;
    let mut any = false;
    let h = 1e-3;
    if let Some(sa) = s.c_f_over_c_k_c_b {
        let dt = (t_scaled(case, c, h, 0.0)? - t) / h; // d t / d ln A
        var += (dt * sa / a).powi(2);
        any = true;
    }
    if let Some(sb) = s.c_d_over_c_k {
        let dt = (t_scaled(case, c, 0.0, h)? - t) / h;
        var += (dt * sb / b).powi(2);
        any = true;
    }
    any.then(|| var.sqrt())
}

/// Figure 10: t_br/tau_f against Ad_eta; data by (Re_lambda, D/d_p), no-breakup cases as crosses
/// at the top, the fitted model per group with its 1-sigma band, and the regime lines.
pub fn breakup_time(rows: &[DataRow], c: &Coefficients, ctx: &FigureContext) -> Chart {
    let pts = points(rows);
    let mut chart = Chart::new(
        &ctx.source.title("Time to breakup (figure 10)"),
        "Ad_{η} = γ / (ρ_{p} u_{rms}^{2} η)",
        "t_{br} / τ_{f}",
    );
    let mut groups: BTreeMap<(i64, i64), Vec<&Point<'_>>> = BTreeMap::new();
    for p in &pts {
        groups.entry(group_key(p)).or_default().push(p);
    }
    let finite_max = pts
        .iter()
        .map(|p| p.row.t_br / p.g.tau_f)
        .filter(|s| s.is_finite())
        .fold(0.0f64, f64::max);
    let mut model_max = 0.0f64;
    let mut none_pts = Vec::new();
    let banded = ctx.sigma.c_f_over_c_k_c_b.is_some() || ctx.sigma.c_d_over_c_k.is_some();
    for (&(re, d), members) in &groups {
        let (marker, color) = marker_for(re, d);
        let mut raw = Vec::new();
        for p in members {
            let y = p.row.t_br / p.g.tau_f;
            if y.is_finite() {
                raw.push((p.g.ad_eta, y));
            } else {
                none_pts.push(p.g.ad_eta);
            }
        }
        let (points, y_err) = ensemble(raw);
        chart.series.push(Series {
            label: group_label(re, d),
            marker,
            color,
            points,
            y_err,
        });
        // The fitted curve for this group's conditions.
        let first = members[0];
        let (lo, hi) = (c.ad_eta_instant, c.ad_eta_crit);
        let mut curve = Vec::new();
        let mut band = Vec::new();
        for k in 1..=120 {
            let a = lo + (hi - lo) * k as f64 / 120.0;
            if let Some(case) = case_at_ad_eta(first, a)
                && let Some(t) = predict(&case, c).t_br_over_tau_f
            {
                curve.push((a, t));
                model_max = model_max.max(t);
                if let Some(s) = t_sigma(&case, c, t, &ctx.sigma) {
                    band.push((a, t - s, t + s));
                }
            }
        }
        chart.curves.push(Curve {
            label: if chart.curves.is_empty() {
                if banded {
                    "G-TAB (4.14), fitted, ±1σ".into()
                } else {
                    "G-TAB (4.14)".into()
                }
            } else {
                String::new()
            },
            dash: Dash::Solid,
            color,
            points: curve,
            band,
        });
    }
    let top = 1.15
        * finite_max
            .max(model_max.min(3.0 * finite_max.max(1.0)))
            .max(1.0);
    if !none_pts.is_empty() {
        chart.series.push(Series {
            label: "no breakup (drawn at the top)".into(),
            marker: Marker::Cross,
            color: usize::MAX,
            points: none_pts.iter().map(|&a| (a, top * 0.97)).collect(),
            y_err: Vec::new(),
        });
    }
    for (a, label, dash) in [
        (c.ad_eta_instant, "instant", Dash::Dotted),
        (c.ad_eta_crit, "crit", Dash::Dashed),
    ] {
        chart.curves.push(Curve {
            label: format!("Ad_{{η,{label}}} = {a:.3}"),
            dash,
            color: usize::MAX,
            points: vec![(a, 0.0), (a, top)],
            band: Vec::new(),
        });
    }
    let amax = pts.iter().map(|p| p.g.ad_eta).fold(c.ad_eta_crit, f64::max);
    chart.x_range = Some((0.0, 1.1 * amax));
    chart.y_range = Some((-0.02 * top, top));
    chart
}

/// Predicted against measured t_br/tau_f for the cases both call delayed, with y = x.
pub fn parity(rows: &[DataRow], c: &Coefficients, ctx: &FigureContext) -> Chart {
    let pts = points(rows);
    let what = ctx.source.data();
    let mut chart = Chart::new(
        &ctx.source
            .title("G-TAB against the measured time to breakup"),
        &format!("{what} t_{{br}} / τ_{{f}}"),
        "G-TAB t_{br} / τ_{f}",
    );
    chart.x_log = true;
    chart.y_log = true;
    let mut groups: BTreeMap<(i64, i64), Vec<(f64, f64)>> = BTreeMap::new();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for p in &pts {
        let y = predict(&p.case, c).t_br_over_tau_f;
        let x = p.row.t_br / p.g.tau_f;
        if let Some(y) = y
            && x.is_finite()
            && x > 0.0
            && y > 0.0
        {
            groups.entry(group_key(p)).or_default().push((x, y));
            lo = lo.min(x.min(y));
            hi = hi.max(x.max(y));
        }
    }
    for ((re, d), pts) in groups {
        let (marker, color) = marker_for(re, d);
        chart.series.push(Series {
            label: group_label(re, d),
            marker,
            color,
            points: pts,
            y_err: Vec::new(),
        });
    }
    if hi > 0.0 {
        let (a, b) = (lo / 1.5, hi * 1.5);
        chart.curves.push(Curve {
            label: "y = x".into(),
            color: usize::MAX,
            points: vec![(a, a), (b, b)],
            ..Curve::default()
        });
        for f in [2.0, 0.5] {
            chart.curves.push(Curve {
                label: if f > 1.0 {
                    "factor 2".into()
                } else {
                    String::new()
                },
                dash: Dash::Dashed,
                color: 6,
                points: vec![(a, a * f), (b, b * f)],
                band: Vec::new(),
            });
        }
        chart.x_range = Some((a, b));
        chart.y_range = Some((a, b));
    }
    chart
}

/// Figure 8: adhesive stress gamma/eta against turbulent stress rho_p u_rms^2, breakup outcome
/// by symbol, and the line gamma/eta = Ad_eta,crit rho_p u_rms^2.
pub fn regime_map(rows: &[DataRow], c: &Coefficients, ctx: &FigureContext) -> Chart {
    let pts = points(rows);
    let mut chart = Chart::new(
        &ctx.source.title("Breakage regime map (figure 8)"),
        "ρ_{p} u_{rms}^{2} (Pa)",
        "γ / η (Pa)",
    );
    chart.x_log = true;
    chart.y_log = true;
    let mut groups: BTreeMap<(i64, i64), Vec<(f64, f64)>> = BTreeMap::new();
    let mut none = Vec::new();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for p in &pts {
        let x = p.row.particle_density * p.row.u_rms * p.row.u_rms;
        let y = p.g.gamma / p.row.eta;
        if y.is_nan() || y <= 0.0 {
            continue;
        }
        lo = lo.min(x);
        hi = hi.max(x);
        if p.row.outcome() == Outcome::None {
            none.push((x, y));
        } else {
            groups.entry(group_key(p)).or_default().push((x, y));
        }
    }
    for ((re, d), pts) in groups {
        let (marker, color) = marker_for(re, d);
        chart.series.push(Series {
            label: format!("breakup, {}", group_label(re, d)),
            marker,
            color,
            points: pts,
            y_err: Vec::new(),
        });
    }
    if !none.is_empty() {
        chart.series.push(Series {
            label: "no breakup".into(),
            marker: Marker::Cross,
            color: usize::MAX,
            points: none,
            y_err: Vec::new(),
        });
    }
    if hi > 0.0 {
        let (a, b) = (lo / 2.0, hi * 2.0);
        chart.curves.push(Curve {
            label: format!("Ad_{{η}} = Ad_{{η,crit}} = {:.3}", c.ad_eta_crit),
            dash: Dash::Dashed,
            color: usize::MAX,
            points: (0..=40)
                .map(|k| {
                    let x = a * (b / a).powf(k as f64 / 40.0);
                    (x, c.ad_eta_crit * x)
                })
                .collect(),
            band: Vec::new(),
        });
    }
    chart
}

/// Figure 9: breakup rate dN_c/dt tau_p against Re_D (1 - Ad_eta/Ad_eta,crit), with the line
/// of (4.15) for the coefficients' rate constant and its 1-sigma band.
pub fn breakup_rate(rows: &[DataRow], c: &Coefficients, ctx: &FigureContext) -> Chart {
    let pts = points(rows);
    let mut chart = Chart::new(
        &ctx.source.title("Breakup rate (figure 9)"),
        "Re_{D} (1 − Ad_{η} / Ad_{η,crit})",
        "−Ṅ_{c} τ_{p}",
    );
    let mut groups: BTreeMap<(i64, i64), Vec<(f64, f64)>> = BTreeMap::new();
    let mut xmax = 0.0f64;
    for p in &pts {
        let Some(rate) = p.row.breakup_rate else {
            continue;
        };
        if rate.is_nan() || rate <= 0.0 {
            continue;
        }
        let x = p.g.re_d * (1.0 - p.g.ad_eta / c.ad_eta_crit);
        xmax = xmax.max(x);
        groups
            .entry(group_key(p))
            .or_default()
            .push((x, rate * p.g.tau_p));
    }
    for ((re, d), pts) in groups {
        let (marker, color) = marker_for(re, d);
        let (points, y_err) = ensemble(pts);
        chart.series.push(Series {
            label: group_label(re, d),
            marker,
            color,
            points,
            y_err,
        });
    }
    if xmax > 0.0 {
        let x1 = 1.1 * xmax;
        let k = c.rate_constant;
        let band = match ctx.sigma.rate_constant {
            Some(s) => (0..=20)
                .map(|i| {
                    let x = x1 * i as f64 / 20.0;
                    (x, (k - s) * x, (k + s) * x)
                })
                .collect(),
            None => Vec::new(),
        };
        let pm = ctx
            .sigma
            .rate_constant
            .map_or(String::new(), |s| format!(" ± {s:.1} (1σ)"));
        chart.curves.push(Curve {
            label: format!("(4.15), slope {k:.1}{pm}"),
            dash: Dash::Dashed,
            color: usize::MAX,
            points: vec![(0.0, 0.0), (x1, x1 * k)],
            band,
        });
    }
    chart
}

/// One run's N_c(t) and R_g(t) read from a `gtab simulate` timeseries.csv.
#[derive(Debug, Clone)]
pub struct History {
    /// Legend label: the adhesion number of the run (from its folder name, `...adhesion_number3`
    /// or `Ad3`, and its result.json), else the folder's name.
    pub label: String,
    /// The adhesion number Ad, the key the runs are ordered by; None = not known.
    pub ad: Option<f64>,
    /// (t/tau_f, N_c).
    pub n_c: Vec<(f64, f64)>,
    /// (t/tau_f, R_g/d_p).
    pub r_g: Vec<(f64, f64)>,
}

/// The nominal adhesion number in a run folder's name: `..._adhesion_number3`, `Ad0.3`, `ad12`.
fn ad_from_name(name: &str) -> Option<f64> {
    let lower = name.to_ascii_lowercase();
    for key in ["adhesion_number", "ad"] {
        if let Some(i) = lower.rfind(key) {
            let rest = &lower[i + key.len()..];
            let rest = rest.trim_start_matches(['_', '=', '-']);
            let num: String = rest
                .chars()
                .take_while(|c| c.is_ascii_digit() || *c == '.' || *c == 'e' || *c == '-')
                .collect();
            if let Ok(v) = num.trim_end_matches(['.', 'e', '-']).parse::<f64>() {
                return Some(v);
            }
        }
    }
    None
}

/// The legend label and Ad of a run in `folder`: its folder name's Ad, with Ad_eta from a
/// result.json beside the timeseries when there is one.
fn history_label(folder: Option<&Path>) -> (String, Option<f64>) {
    let name = folder
        .and_then(|p| p.file_name())
        .map(|n| n.to_string_lossy().into_owned());
    let result: Option<serde_json::Value> = folder
        .and_then(|d| std::fs::read_to_string(d.join("result.json")).ok())
        .and_then(|t| serde_json::from_str(&t).ok());
    let get = |k: &str| {
        result
            .as_ref()
            .and_then(|r| r.get(k))
            .and_then(|v| v.as_f64())
    };
    let ad = name.as_deref().and_then(ad_from_name).or(get("ad"));
    let fmt = |v: f64| {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    };
    let label = match (ad, get("ad_eta")) {
        (Some(a), Some(e)) => format!("Ad = {} (Ad_{{η}} = {:.2})", fmt(a), e),
        (Some(a), None) => format!("Ad = {}", fmt(a)),
        _ => name.unwrap_or_else(|| "run".into()),
    };
    (label, ad)
}

/// Reads the columns t_over_tau_f, n_c and r_g_over_dp of a timeseries.csv.
pub fn read_history(path: &Path) -> Result<History, PlotError> {
    let bad = |message: String| PlotError::Input {
        path: path.to_path_buf(),
        message,
    };
    let mut rd = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| bad(e.to_string()))?;
    let headers = rd.headers().map_err(|e| bad(e.to_string()))?.clone();
    let col = |name: &str| {
        headers
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| bad(format!("the header has no column `{name}`")))
    };
    let (it, inc, irg) = (col("t_over_tau_f")?, col("n_c")?, col("r_g_over_dp")?);
    let (label, ad) = history_label(path.parent());
    let mut h = History {
        label,
        ad,
        n_c: Vec::new(),
        r_g: Vec::new(),
    };
    for rec in rd.records() {
        let rec = rec.map_err(|e| bad(e.to_string()))?;
        let line = rec.position().map_or(0, |p| p.line());
        let get = |i: usize, name: &str| -> Result<f64, PlotError> {
            let cell = rec.get(i).unwrap_or("");
            cell.parse::<f64>().map_err(|_| {
                bad(format!(
                    "line {line}, column `{name}`: value `{cell}` is not a number"
                ))
            })
        };
        let t = get(it, "t_over_tau_f")?;
        h.n_c.push((t, get(inc, "n_c")?));
        let rg = get(irg, "r_g_over_dp")?;
        if rg.is_finite() {
            h.r_g.push((t, rg));
        }
    }
    Ok(h)
}

/// Figure 6: N_c(t) (a) and R_g(t)/d_p (b) of several runs (DNS), ordered by Ad, as panels of
/// at most [`PALETTE_SIZE`] runs each (so no colour repeats within a panel).
pub fn history(runs: &[History]) -> (Vec<Chart>, Vec<Chart>) {
    let mut order: Vec<&History> = runs.iter().collect();
    order.sort_by(|a, b| match (a.ad, b.ad) {
        (Some(x), Some(y)) => x.total_cmp(&y),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => a.label.cmp(&b.label),
    });
    // As many panels as needed, the runs shared evenly among them.
    let panels = order.len().div_ceil(PALETTE_SIZE).max(1);
    let per = order.len().div_ceil(panels).max(1);
    let chunks: Vec<&[&History]> = order.chunks(per).collect();
    let n = chunks.len();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for (k, chunk) in chunks.iter().enumerate() {
        let part = if n > 1 {
            format!(" ({} of {n})", k + 1)
        } else {
            String::new()
        };
        let mut ca = Chart::new(
            &format!("Particles in the aggregate (figure 6a): DNS{part}"),
            "t / τ_{f}",
            "N_{c}",
        );
        let mut cb = Chart::new(
            &format!("Gyration radius of the aggregate (figure 6b): DNS{part}"),
            "t / τ_{f}",
            "R_{g} / d_{p}",
        );
        for (i, r) in chunk.iter().enumerate() {
            // Dash patterns alternate too, so neighbours differ for colour-blind readers.
            let dash = [Dash::Solid, Dash::Dashed, Dash::Dotted][i % 3];
            ca.curves.push(Curve {
                label: r.label.clone(),
                dash,
                color: i,
                points: r.n_c.clone(),
                band: Vec::new(),
            });
            cb.curves.push(Curve {
                label: r.label.clone(),
                dash,
                color: i,
                points: r.r_g.clone(),
                band: Vec::new(),
            });
        }
        // N_c from 0 to the largest value of any run (fragments can rejoin and exceed N_c0).
        let top = chunk
            .iter()
            .flat_map(|r| r.n_c.iter().map(|p| p.1))
            .fold(0.0f64, f64::max);
        if top > 0.0 {
            ca.y_range = Some((0.0, 1.05 * top));
        }
        a.push(ca);
        b.push(cb);
    }
    (a, b)
}

/// Writes the four dataset figures into `dir` (breakup_time, parity, regime_map, breakup_rate;
/// each .png and .svg). A figure with nothing to draw (e.g. no breakup_rate column) is skipped
/// and listed in the second return value with the reason.
pub fn dataset_figures(
    rows: &[DataRow],
    c: &Coefficients,
    ctx: &FigureContext,
    dir: &Path,
) -> Result<(Vec<PathBuf>, Vec<String>), PlotError> {
    let mut written = Vec::new();
    let mut skipped = Vec::new();
    for (name, chart) in [
        ("breakup_time", breakup_time(rows, c, ctx)),
        ("parity", parity(rows, c, ctx)),
        ("regime_map", regime_map(rows, c, ctx)),
        ("breakup_rate", breakup_rate(rows, c, ctx)),
    ] {
        match render(&chart, &dir.join(name)) {
            Ok((png, svg)) => {
                written.push(png);
                written.push(svg);
            }
            Err(PlotError::NoData(_)) => skipped.push(format!("{name}: no data to draw")),
            Err(e) => return Err(e),
        }
    }
    Ok((written, skipped))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::synthetic::paper_grid;
    use crate::plot::chart::decode_png;

    #[test]
    fn dataset_figures_are_valid_png_and_svg() {
        let c = Coefficients::default();
        let rows = paper_grid(&c, &[0.3, 0.8, 1.2, 1.6, 2.5], &[10.0, 20.0], 0.05, 5);
        let dir = tempfile::tempdir().unwrap();
        let ctx = FigureContext {
            source: DataSource::Synthetic,
            sigma: Sigma {
                c_f_over_c_k_c_b: Some(400.0),
                c_d_over_c_k: Some(150.0),
                rate_constant: Some(3.0),
            },
        };
        let (files, skipped) = dataset_figures(&rows, &c, &ctx, dir.path()).unwrap();
        assert!(skipped.is_empty(), "{skipped:?}");
        assert_eq!(files.len(), 8);
        for f in &files {
            let bytes = std::fs::read(f).unwrap();
            if f.extension().unwrap() == "png" {
                assert_eq!(decode_png(&bytes), crate::plot::chart::PANEL_SIZE);
            } else {
                let s = String::from_utf8(bytes).unwrap();
                assert!(s.contains("<svg") && s.trim_end().ends_with("</svg>"));
                // Rich text: Re_λ and d_p with subscripts, as separate text pieces.
                assert!(
                    s.contains("\nλ\n") && s.contains("≈ 64, D/d"),
                    "{}",
                    f.display()
                );
                assert!(s.contains("synthetic"), "{}", f.display());
                assert!(!s.contains("DNS"), "{}", f.display());
            }
        }
    }

    #[test]
    fn measured_re_lambda_is_drawn_under_the_nearest_nominal_value() {
        for (measured, nominal) in [
            (22.0, 30.0),
            (26.0, 30.0),
            (36.5, 43.0),
            (47.0, 43.0),
            (54.4, 64.0),
            (66.0, 64.0),
            (20.0, 20.0),
            (100.0, 100.0),
        ] {
            assert_eq!(nominal_re_lambda(measured), nominal, "{measured}");
        }
    }

    #[test]
    fn history_reads_timeseries_and_names_bad_cells() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run_a");
        std::fs::create_dir_all(&run).unwrap();
        let p = run.join("timeseries.csv");
        std::fs::write(&p, "t,t_over_tau_f,n_c,r_g_over_dp,d_f,surface_stress,largest_cluster,re_lambda\n0,0,682,3.8,2.9,1,682,30\n1e-3,1,600,3.5,2.8,1,600,30\n2e-3,2,500,3.1,2.7,1,500,30\n").unwrap();
        let h = read_history(&p).unwrap();
        assert_eq!(h.label, "run_a");
        assert_eq!(h.n_c, vec![(0.0, 682.0), (1.0, 600.0), (2.0, 500.0)]);
        let (a, b) = history(std::slice::from_ref(&h));
        let (png, _) = render(&a[0], &dir.path().join("n_c")).unwrap();
        decode_png(&std::fs::read(png).unwrap());
        render(&b[0], &dir.path().join("r_g")).unwrap();
        // Runs are labelled by their adhesion number, at most 8 per panel, ordered by Ad.
        let runs: Vec<History> = (0..12)
            .map(|k| {
                let d = dir.path().join(format!("{k:04}_adhesion_number{}", 12 - k));
                std::fs::create_dir_all(&d).unwrap();
                let p = d.join("timeseries.csv");
                std::fs::write(&p, "t_over_tau_f,n_c,r_g_over_dp\n0,682,3.8\n1,600,3.5\n").unwrap();
                read_history(&p).unwrap()
            })
            .collect();
        let (a, _) = history(&runs);
        assert_eq!(a.len(), 2);
        assert_eq!(a[0].curves.len(), 6);
        assert_eq!(a[1].curves.len(), 6);
        assert_eq!(a[0].curves[0].label, "Ad = 1");
        assert_eq!(a[1].curves[5].label, "Ad = 12");
        assert_eq!(ad_from_name("Ad0.3"), Some(0.3));
        assert_eq!(ad_from_name("0003_adhesion_number6.5"), Some(6.5));
        std::fs::write(&p, "t_over_tau_f,n_c,r_g_over_dp\n0,x,1\n").unwrap();
        let e = read_history(&p).unwrap_err().to_string();
        assert!(
            e.ends_with("line 2, column `n_c`: value `x` is not a number"),
            "{e}"
        );
    }
}

#[cfg(test)]
mod more_tests {
    use super::*;

    #[test]
    fn ensembles_become_mean_and_sample_sigma() {
        let (p, e) = ensemble(vec![(2.0, 3.0), (1.0, 10.0), (1.0, 14.0)]);
        assert_eq!(p, vec![(1.0, 12.0), (2.0, 3.0)]);
        assert!((e[0] - 8f64.sqrt()).abs() < 1e-12 && e[1] == 0.0, "{e:?}");
    }

    #[test]
    fn sigma_reads_the_fit_uncertainty_table() {
        let s = Sigma::from_toml(
            "[coefficients]\nc_f = 1.0\n[fit.uncertainty]\nc_d_over_c_k = 32.0\nrate_constant = 18.7\n",
        );
        assert_eq!(s.c_d_over_c_k, Some(32.0));
        assert_eq!(s.rate_constant, Some(18.7));
        assert_eq!(s.c_f_over_c_k_c_b, None);
    }

    #[test]
    fn the_band_of_the_fitted_curve_widens_with_sigma() {
        let c = Coefficients::default();
        let rows = crate::calibrate::synthetic::paper_grid(&c, &[0.8, 1.2, 1.6], &[10.0], 0.0, 1);
        let narrow = FigureContext {
            sigma: Sigma {
                c_d_over_c_k: Some(15.0),
                ..Sigma::default()
            },
            ..FigureContext::default()
        };
        let wide = FigureContext {
            sigma: Sigma {
                c_d_over_c_k: Some(150.0),
                ..Sigma::default()
            },
            ..FigureContext::default()
        };
        let w = |ctx: &FigureContext| {
            let ch = breakup_time(&rows, &c, ctx);
            let b = &ch.curves[0].band;
            assert!(!b.is_empty());
            b.iter().map(|(_, lo, hi)| hi - lo).fold(0.0f64, f64::max)
        };
        let (n, wd) = (w(&narrow), w(&wide));
        assert!(n > 0.0 && (wd / n - 10.0).abs() < 0.5, "{n} {wd}");
    }
}
