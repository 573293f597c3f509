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
//! values), filled for D/d_p <= 15 and hollow above, crosses for no breakup.

use super::chart::{Chart, Curve, Marker, PALETTE_SIZE, PlotError, Series, render};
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

/// The paper's nominal Re_lambda (table 1), to which a measured value within 20 % is assigned:
/// a campaign at one forcing gives Re_lambda scattered by a few per cent from case to case.
const NOMINAL_RE_LAMBDA: [f64; 3] = [30.0, 43.0, 64.0];

/// Group key: (Re_lambda, the nearest nominal value within 20 % or else rounded; D/d_p rounded).
fn group_key(p: &Point<'_>) -> (i64, i64) {
    let re = p.row.re_lambda.unwrap_or(p.g.re_lambda);
    let nominal = NOMINAL_RE_LAMBDA
        .into_iter()
        .find(|n| (re / n - 1.0).abs() < 0.2)
        .unwrap_or(re);
    (
        nominal.round() as i64,
        (p.row.aggregate_diameter / p.row.particle_diameter).round() as i64,
    )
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
    format!("Re_lambda ~ {re}, D/d_p = {d}")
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

/// Figure 10: t_br/tau_f against Ad_eta; data by (Re_lambda, D/d_p), no-breakup cases as crosses
/// at the top, the fitted model per group, and the regime lines.
pub fn breakup_time(rows: &[DataRow], c: &Coefficients) -> Chart {
    let pts = points(rows);
    let mut chart = Chart::new(
        "Time to breakup (figure 10)",
        "Ad_eta = gamma / (rho_p u_rms^2 eta)",
        "t_br / tau_f",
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
    for (&(re, d), members) in &groups {
        let (marker, color) = marker_for(re, d);
        let mut s = Series {
            label: group_label(re, d),
            marker,
            color,
            points: Vec::new(),
        };
        for p in members {
            let y = p.row.t_br / p.g.tau_f;
            if y.is_finite() {
                s.points.push((p.g.ad_eta, y));
            } else {
                none_pts.push(p.g.ad_eta);
            }
        }
        chart.series.push(s);
        // The fitted curve for this group's conditions.
        let first = members[0];
        let (lo, hi) = (c.ad_eta_instant, c.ad_eta_crit);
        let mut curve = Vec::new();
        for k in 1..=120 {
            let a = lo + (hi - lo) * k as f64 / 120.0;
            if let Some(case) = case_at_ad_eta(first, a)
                && let Some(t) = predict(&case, c).t_br_over_tau_f
            {
                curve.push((a, t));
                model_max = model_max.max(t);
            }
        }
        chart.curves.push(Curve {
            label: if chart.curves.is_empty() {
                "G-TAB (4.14), fitted".into()
            } else {
                String::new()
            },
            dashed: false,
            color,
            points: curve,
        });
    }
    let top = 1.15
        * finite_max
            .max(model_max.min(3.0 * finite_max.max(1.0)))
            .max(1.0);
    if !none_pts.is_empty() {
        chart.series.push(Series {
            label: "no breakup (plotted at the top)".into(),
            marker: Marker::Cross,
            color: usize::MAX,
            points: none_pts.iter().map(|&a| (a, top * 0.97)).collect(),
        });
    }
    for (a, label) in [
        (c.ad_eta_instant, "Ad_eta,instant"),
        (c.ad_eta_crit, "Ad_eta,crit"),
    ] {
        chart.curves.push(Curve {
            label: format!("{label} = {a:.3}"),
            dashed: true,
            color: if label.ends_with("crit") { 6 } else { 5 },
            points: vec![(a, 0.0), (a, top)],
        });
    }
    let amax = pts.iter().map(|p| p.g.ad_eta).fold(c.ad_eta_crit, f64::max);
    chart.x_range = Some((0.0, 1.1 * amax));
    chart.y_range = Some((-0.02 * top, top));
    chart
}

/// Predicted against measured t_br/tau_f for the cases both call delayed, with y = x.
pub fn parity(rows: &[DataRow], c: &Coefficients) -> Chart {
    let pts = points(rows);
    let mut chart = Chart::new(
        "G-TAB against DNS time to breakup",
        "measured t_br / tau_f",
        "G-TAB t_br / tau_f",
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
        });
    }
    if hi > 0.0 {
        let (a, b) = (lo / 1.5, hi * 1.5);
        chart.curves.push(Curve {
            label: "y = x".into(),
            dashed: false,
            color: usize::MAX,
            points: vec![(a, a), (b, b)],
        });
        for f in [2.0, 0.5] {
            chart.curves.push(Curve {
                label: if f > 1.0 {
                    "factor 2".into()
                } else {
                    String::new()
                },
                dashed: true,
                color: 6,
                points: vec![(a, a * f), (b, b * f)],
            });
        }
        chart.x_range = Some((a, b));
        chart.y_range = Some((a, b));
    }
    chart
}

/// Figure 8: adhesive stress gamma/eta against turbulent stress rho_p u_rms^2, breakup outcome
/// by symbol, and the line gamma/eta = Ad_eta,crit rho_p u_rms^2.
pub fn regime_map(rows: &[DataRow], c: &Coefficients) -> Chart {
    let pts = points(rows);
    let mut chart = Chart::new(
        "Breakage regime map (figure 8)",
        "rho_p u_rms^2 (Pa)",
        "gamma / eta (Pa)",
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
        });
    }
    if !none.is_empty() {
        chart.series.push(Series {
            label: "no breakup".into(),
            marker: Marker::Cross,
            color: usize::MAX,
            points: none,
        });
    }
    if hi > 0.0 {
        let (a, b) = (lo / 2.0, hi * 2.0);
        chart.curves.push(Curve {
            label: format!("Ad_eta = Ad_eta,crit = {:.3}", c.ad_eta_crit),
            dashed: true,
            color: usize::MAX,
            points: (0..=40)
                .map(|k| {
                    let x = a * (b / a).powf(k as f64 / 40.0);
                    (x, c.ad_eta_crit * x)
                })
                .collect(),
        });
    }
    chart
}

/// Figure 9: breakup rate dN_c/dt tau_p against Re_D (1 - Ad_eta/Ad_eta,crit), with the line
/// of (4.15) for the coefficients' rate constant.
pub fn breakup_rate(rows: &[DataRow], c: &Coefficients) -> Chart {
    let pts = points(rows);
    let mut chart = Chart::new(
        "Breakup rate (figure 9)",
        "Re_D (1 - Ad_eta / Ad_eta,crit)",
        "|dN_c/dt| tau_p",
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
        chart.series.push(Series {
            label: group_label(re, d),
            marker,
            color,
            points: pts,
        });
    }
    if xmax > 0.0 {
        chart.curves.push(Curve {
            label: format!(
                "(4.15): {:.3} Re_D (1 - Ad_eta/Ad_eta,crit)",
                c.rate_constant
            ),
            dashed: true,
            color: usize::MAX,
            points: vec![(0.0, 0.0), (1.1 * xmax, 1.1 * xmax * c.rate_constant)],
        });
    }
    chart
}

/// One run's N_c(t) and R_g(t) read from a `gtab simulate` timeseries.csv.
#[derive(Debug, Clone)]
pub struct History {
    /// Legend label (the run folder's name).
    pub label: String,
    /// (t/tau_f, N_c).
    pub n_c: Vec<(f64, f64)>,
    /// (t/tau_f, R_g/d_p).
    pub r_g: Vec<(f64, f64)>,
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
    let mut h = History {
        label: path.parent().and_then(|p| p.file_name()).map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        ),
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

/// Figure 6: N_c(t) (a) and R_g(t)/d_p (b) of several runs, as two charts.
pub fn history(runs: &[History]) -> (Chart, Chart) {
    let mut a = Chart::new(
        "Number of particles in the aggregate (figure 6a)",
        "t / tau_f",
        "N_c",
    );
    let mut b = Chart::new(
        "Gyration radius of the aggregate (figure 6b)",
        "t / tau_f",
        "R_g / d_p",
    );
    for (i, r) in runs.iter().enumerate() {
        // the palette has 8 colours: the next 8 runs reuse them dashed
        let dashed = (i / PALETTE_SIZE) % 2 == 1;
        a.curves.push(Curve {
            label: r.label.clone(),
            dashed,
            color: i,
            points: r.n_c.clone(),
        });
        b.curves.push(Curve {
            label: r.label.clone(),
            dashed,
            color: i,
            points: r.r_g.clone(),
        });
    }
    (a, b)
}

/// Writes the four dataset figures into `dir` (breakup_time, parity, regime_map, breakup_rate;
/// each .png and .svg). A figure with nothing to draw (e.g. no breakup_rate column) is skipped
/// and listed in the second return value with the reason.
pub fn dataset_figures(
    rows: &[DataRow],
    c: &Coefficients,
    dir: &Path,
) -> Result<(Vec<PathBuf>, Vec<String>), PlotError> {
    let mut written = Vec::new();
    let mut skipped = Vec::new();
    for (name, chart) in [
        ("breakup_time", breakup_time(rows, c)),
        ("parity", parity(rows, c)),
        ("regime_map", regime_map(rows, c)),
        ("breakup_rate", breakup_rate(rows, c)),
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
        let (files, skipped) = dataset_figures(&rows, &c, dir.path()).unwrap();
        assert!(skipped.is_empty(), "{skipped:?}");
        assert_eq!(files.len(), 8);
        for f in &files {
            let bytes = std::fs::read(f).unwrap();
            if f.extension().unwrap() == "png" {
                assert_eq!(decode_png(&bytes), (1000, 750));
            } else {
                let s = String::from_utf8(bytes).unwrap();
                assert!(s.contains("<svg") && s.trim_end().ends_with("</svg>"));
                assert!(s.contains("Re_lambda ~ 64, D/d_p = 20"), "{}", f.display());
            }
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
        let (a, b) = history(&[h]);
        let (png, _) = render(&a, &dir.path().join("n_c")).unwrap();
        decode_png(&std::fs::read(png).unwrap());
        render(&b, &dir.path().join("r_g")).unwrap();
        std::fs::write(&p, "t_over_tau_f,n_c,r_g_over_dp\n0,x,1\n").unwrap();
        let e = read_history(&p).unwrap_err().to_string();
        assert!(
            e.ends_with("line 2, column `n_c`: value `x` is not a number"),
            "{e}"
        );
    }
}
