//! A small chart description (scatter series with error bars, curves with 1-sigma bands,
//! reference lines) and its rendering to PNG and SVG with plotters. The figure builders in
//! [`super::figures`] only fill a [`Chart`].
//!
//! Logarithmic axes are plotters' own (`log_scale`) with ticks chosen here: labelled decades
//! (10ⁿ) and unlabelled minor lines at 2-9 x 10ⁿ; an axis with fewer than three decades also
//! labels 2 and 5 x 10ⁿ (or every integer multiple, or linear steps over a narrower span).
//! Titles, axis labels and legend entries are rich text: `_{...}` sets a subscript and `^{...}`
//! a superscript (Greek letters are plain Unicode, which DejaVu Sans has). The legend stands in
//! a column right of the axes, and every curve, band and error bar is clipped to the axes.

use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
/// Pixel coordinates of the backend.
type BackendCoord = (i32, i32);
use std::path::{Path, PathBuf};

/// Marker shape of a scatter series.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Marker {
    /// Filled circle.
    #[default]
    Circle,
    /// Hollow circle.
    HollowCircle,
    /// Filled triangle.
    Triangle,
    /// Filled square.
    Square,
    /// Hollow square.
    HollowSquare,
    /// Diagonal cross (the paper's "no breakup" symbol).
    Cross,
    /// Plus sign.
    Plus,
}

/// A scatter series.
#[derive(Debug, Clone, Default)]
pub struct Series {
    /// Legend text (rich text; empty: not in the legend).
    pub label: String,
    /// Marker shape.
    pub marker: Marker,
    /// Colour index into the palette (`usize::MAX` = black).
    pub color: usize,
    /// Data points (x, y).
    pub points: Vec<(f64, f64)>,
    /// 1-sigma of each point's y (drawn as an error bar); empty = none, else one per point
    /// (0 = no bar).
    pub y_err: Vec<f64>,
}

/// How a curve is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Dash {
    /// Solid line.
    #[default]
    Solid,
    /// Long dashes.
    Dashed,
    /// Dots.
    Dotted,
}

/// A curve (polyline).
#[derive(Debug, Clone, Default)]
pub struct Curve {
    /// Legend text (rich text; empty: not in the legend).
    pub label: String,
    /// Stroke.
    pub dash: Dash,
    /// Colour index into the palette (`usize::MAX` = black).
    pub color: usize,
    /// Points (x, y), in drawing order.
    pub points: Vec<(f64, f64)>,
    /// A shaded band (x, lower, upper), e.g. the curve's 1-sigma; empty = none.
    pub band: Vec<(f64, f64, f64)>,
}

/// What to draw.
#[derive(Debug, Clone)]
pub struct Chart {
    /// Caption above the plot (rich text).
    pub title: String,
    /// x-axis label (rich text).
    pub x_label: String,
    /// y-axis label (rich text).
    pub y_label: String,
    /// log10 x axis.
    pub x_log: bool,
    /// log10 y axis.
    pub y_log: bool,
    /// Scatter series.
    pub series: Vec<Series>,
    /// Curves.
    pub curves: Vec<Curve>,
    /// Optional fixed ranges (data units); None = from the data with a margin.
    pub x_range: Option<(f64, f64)>,
    /// Optional fixed y range.
    pub y_range: Option<(f64, f64)>,
}

impl Chart {
    /// An empty chart with the given labels and linear axes.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Chart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_log: false,
            y_log: false,
            series: Vec::new(),
            curves: Vec::new(),
            x_range: None,
            y_range: None,
        }
    }
}

/// Errors drawing a chart.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The chart has no finite point to draw.
    #[error("{0}: nothing to plot (no finite data point)")]
    NoData(String),
    /// plotters failed (file not writable, font missing).
    #[error("{path}: {message}")]
    Draw {
        /// The file being written.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
    /// A data file could not be read.
    #[error("{path}: {message}")]
    Input {
        /// The file.
        path: PathBuf,
        /// What is wrong (line, column).
        message: String,
    },
}

/// Number of colours in the palette, and the most series or curves one panel should carry.
pub const PALETTE_SIZE: usize = 8;

/// Colour-blind-safe palette (Okabe-Ito; the yellow darkened to read on white).
const PALETTE: [RGBColor; PALETTE_SIZE] = [
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(120, 120, 120),
    RGBColor(180, 165, 20),
];

fn color(i: usize) -> RGBColor {
    if i == usize::MAX {
        BLACK
    } else {
        PALETTE[i % PALETTE.len()]
    }
}

/// Registers the embedded DejaVu fonts as "sans-serif" (idempotent), every style the figures
/// use. plotters with the ab_glyph feature has no system fonts: without this, drawing text
/// fails with FontUnavailable.
pub fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let fonts: [(FontStyle, &'static [u8]); 4] = [
            (FontStyle::Normal, dejavu::sans::regular()),
            (FontStyle::Bold, dejavu::sans::bold()),
            (FontStyle::Italic, dejavu::sans::oblique()),
            (FontStyle::Oblique, dejavu::sans::oblique()),
        ];
        for (style, bytes) in fonts {
            // The embedded fonts are valid TrueType files; an error here cannot happen.
            let _ = plotters::style::register_font("sans-serif", style, bytes);
        }
    });
}

/// Vertical placement of a piece of rich text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Level {
    Normal,
    Sub,
    Sup,
}

/// Splits rich text into pieces: `_{...}` subscript, `^{...}` superscript (no nesting); a `_`
/// or `^` not followed by `{` is literal.
fn rich_pieces(s: &str) -> Vec<(String, Level)> {
    let mut out: Vec<(String, Level)> = Vec::new();
    let mut cur = String::new();
    let mut chars = s.chars().peekable();
    while let Some(c) = chars.next() {
        if (c == '_' || c == '^') && chars.peek() == Some(&'{') {
            chars.next();
            let mut inner = String::new();
            for d in chars.by_ref() {
                if d == '}' {
                    break;
                }
                inner.push(d);
            }
            if !cur.is_empty() {
                out.push((std::mem::take(&mut cur), Level::Normal));
            }
            out.push((inner, if c == '_' { Level::Sub } else { Level::Sup }));
        } else {
            cur.push(c);
        }
    }
    if !cur.is_empty() {
        out.push((cur, Level::Normal));
    }
    out
}

/// Rich text as plain text (the pieces joined), for messages and tests.
pub fn plain_text(s: &str) -> String {
    rich_pieces(s).into_iter().map(|p| p.0).collect()
}

/// Draws rich text `s` of font size `size` (px). `at` is the centre of the text's line for
/// `center`, else its left end (top end when `vertical`: read bottom to top).
pub(crate) fn draw_rich<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &str,
    at: BackendCoord,
    size: f64,
    center: bool,
    vertical: bool,
    col: &RGBColor,
) -> Result<(), String> {
    let pieces = rich_pieces(s);
    let style_of = |l: Level| {
        let sz = if l == Level::Normal {
            size
        } else {
            0.72 * size
        };
        let st = TextStyle::from(("sans-serif", sz).into_font()).color(col);
        let st = st.pos(Pos::new(HPos::Left, VPos::Center));
        if vertical {
            st.transform(FontTransform::Rotate270)
        } else {
            st
        }
    };
    let widths: Vec<i32> = pieces
        .iter()
        .map(|(t, l)| {
            let st = TextStyle::from(
                (
                    "sans-serif",
                    if *l == Level::Normal {
                        size
                    } else {
                        0.72 * size
                    },
                )
                    .into_font(),
            );
            area.estimate_text_size(t, &st)
                .map(|(w, _)| w as i32)
                .unwrap_or(0)
        })
        .collect();
    let total: i32 = widths.iter().sum();
    let mut along = if center { -total / 2 } else { 0 };
    let shift = |l: Level| match l {
        Level::Normal => 0,
        Level::Sub => (0.3 * size) as i32,
        Level::Sup => -(0.38 * size) as i32,
    };
    for ((t, l), w) in pieces.iter().zip(&widths) {
        let pos = if vertical {
            (at.0 + shift(*l), at.1 - along)
        } else {
            (at.0 + along, at.1 + shift(*l))
        };
        area.draw_text(t, &style_of(*l), pos)
            .map_err(|e| e.to_string())?;
        along += w;
    }
    Ok(())
}

fn transform(v: f64, log: bool) -> Option<f64> {
    if !v.is_finite() {
        return None;
    }
    if log {
        (v > 0.0).then(|| v.log10())
    } else {
        Some(v)
    }
}

fn untransform(v: f64, log: bool) -> f64 {
    if log { 10f64.powf(v) } else { v }
}

fn axis_range(
    values: impl Iterator<Item = f64>,
    fixed: Option<(f64, f64)>,
    log: bool,
) -> Option<(f64, f64)> {
    if let Some((a, b)) = fixed {
        let (a, b) = (transform(a, log)?, transform(b, log)?);
        return (b > a).then_some((a, b));
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return None;
    }
    let span = if hi > lo {
        hi - lo
    } else if log {
        0.5
    } else {
        lo.abs().max(1.0)
    };
    let m = 0.06 * span;
    Some((lo - m, hi + m))
}

/// The labelled and the minor ticks of a log axis over [lo, hi] (data units, lo > 0).
fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let (d0, d1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let inside = |v: f64| v >= lo * (1.0 - 1e-12) && v <= hi * (1.0 + 1e-12);
    let multiples = |ms: &[f64]| -> Vec<f64> {
        (d0..=d1)
            .flat_map(|d| ms.iter().map(move |m| m * 10f64.powi(d)))
            .filter(|v| inside(*v))
            .collect()
    };
    let all: Vec<f64> = multiples(&[1., 2., 3., 4., 5., 6., 7., 8., 9.]);
    let decades = multiples(&[1.0]);
    if decades.len() >= 3 {
        let step = decades.len().div_ceil(8);
        let bold: Vec<f64> = decades.iter().copied().step_by(step).collect();
        let light = if decades.len() <= 12 {
            all.into_iter().filter(|v| !decades.contains(v)).collect()
        } else {
            decades.into_iter().filter(|v| !bold.contains(v)).collect()
        };
        return (bold, light);
    }
    let bold = multiples(&[1.0, 2.0, 5.0]);
    if bold.len() >= 3 {
        let light = all.into_iter().filter(|v| !bold.contains(v)).collect();
        return (bold, light);
    }
    if all.len() >= 3 {
        return (all, Vec::new());
    }
    // Under a factor of ~3: evenly spaced "nice" steps.
    let raw = (hi - lo) / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (
        (first..=last).map(|k| k as f64 * step).collect(),
        Vec::new(),
    )
}

fn superscript(n: i32) -> String {
    n.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            _ => '⁹',
        })
        .collect()
}

/// A tick label of a log axis: 10ⁿ for decades, m×10ⁿ or a plain number for the others.
fn log_tick_label(v: f64) -> String {
    let d = v.log10().floor() as i32;
    let m = v / 10f64.powi(d);
    if (m - 1.0).abs() < 1e-9 {
        return format!("10{}", superscript(d));
    }
    if (1e-2..1e5).contains(&v) {
        return linear_tick_label(v);
    }
    if (m - m.round()).abs() < 1e-6 {
        format!("{}×10{}", m.round(), superscript(d))
    } else {
        format!("{m:.2}×10{}", superscript(d))
    }
}

fn linear_tick_label(v: f64) -> String {
    if v != 0.0 && (v.abs() >= 1e5 || v.abs() < 1e-2) {
        let d = v.abs().log10().floor() as i32;
        let m = v / 10f64.powi(d);
        let ms = format!("{m:.2}");
        let ms = ms.trim_end_matches('0').trim_end_matches('.');
        return format!("{ms}×10{}", superscript(d));
    }
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// Space right of the axes for the legend, px.
const LEGEND_WIDTH: u32 = 300;

/// One legend entry's sample.
enum Sample {
    Line(RGBColor, Dash, bool),
    Marker(Marker, RGBColor, bool),
}

/// Draws a dashed or dotted polyline in pixel space on `area` (plotters' own dashed series
/// have no legend sample, and dotted lines none at all).
fn stroke_pixels<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &[BackendCoord],
    col: RGBColor,
    dash: Dash,
) -> Result<(), String> {
    let style = col.stroke_width(2);
    let (on, off) = match dash {
        Dash::Solid => {
            return area
                .draw(&PathElement::new(p.to_vec(), style))
                .map_err(|e| e.to_string());
        }
        Dash::Dashed => (9.0, 6.0),
        Dash::Dotted => (2.5, 4.5),
    };
    let mut phase = 0.0f64;
    for w in p.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (dx, dy) = ((b.0 - a.0) as f64, (b.1 - a.1) as f64);
        let len = (dx * dx + dy * dy).sqrt();
        let mut s = 0.0;
        while s < len {
            let period = on + off;
            let in_on = phase < on;
            let left = if in_on { on - phase } else { period - phase };
            // At least 1e-3 px a step: rounding must not stall the walk along the line.
            let e = (s + left.max(1e-3)).min(len);
            if in_on {
                let at = |t: f64| {
                    (
                        (a.0 as f64 + dx * t / len).round() as i32,
                        (a.1 as f64 + dy * t / len).round() as i32,
                    )
                };
                area.draw(&PathElement::new(vec![at(s), at(e)], style))
                    .map_err(|e| e.to_string())?;
            }
            phase = (phase + (e - s)) % period;
            s = e;
        }
    }
    Ok(())
}

fn draw<DB: DrawingBackend>(chart: &Chart, root: &DrawingArea<DB, Shift>) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let pts = |p: &[(f64, f64)]| -> Vec<(f64, f64)> {
        p.iter()
            .filter_map(|&(x, y)| Some((transform(x, chart.x_log)?, transform(y, chart.y_log)?)))
            .collect()
    };
    let series: Vec<Vec<(f64, f64)>> = chart.series.iter().map(|s| pts(&s.points)).collect();
    let curves: Vec<Vec<(f64, f64)>> = chart.curves.iter().map(|c| pts(&c.points)).collect();
    // Ranges come from the scatter data when there is any (curves are clipped to them).
    let data_pts: Vec<(f64, f64)> = if series.iter().any(|s| !s.is_empty()) {
        series.iter().flatten().copied().collect()
    } else {
        curves.iter().flatten().copied().collect()
    };
    let xr = axis_range(data_pts.iter().map(|p| p.0), chart.x_range, chart.x_log)
        .ok_or_else(|| "no finite data".to_string())?;
    let yr = axis_range(data_pts.iter().map(|p| p.1), chart.y_range, chart.y_log)
        .ok_or_else(|| "no finite data".to_string())?;
    let (x0, x1) = (
        untransform(xr.0, chart.x_log),
        untransform(xr.1, chart.x_log),
    );
    let (y0, y1) = (
        untransform(yr.0, chart.y_log),
        untransform(yr.1, chart.y_log),
    );
    // An axis labelled at decades only shows 10ⁿ; one with 2 and 5 x 10ⁿ too, plain numbers.
    let decades_only = |b: &[f64]| {
        b.iter().all(|v| {
            let m = v / 10f64.powf(v.log10().floor());
            (m - 1.0).abs() < 1e-9
        })
    };
    let plain = (
        chart.x_log && !decades_only(&log_ticks(x0, x1).0),
        chart.y_log && !decades_only(&log_ticks(y0, y1).0),
    );
    match (chart.x_log, chart.y_log) {
        (false, false) => draw_in(chart, root, x0..x1, y0..y1, (xr, yr), plain),
        (true, false) => {
            let (b, l) = log_ticks(x0, x1);
            let x = (x0..x1).log_scale().with_key_points(b).with_light_points(l);
            draw_in(chart, root, x, y0..y1, (xr, yr), plain)
        }
        (false, true) => {
            let (b, l) = log_ticks(y0, y1);
            let y = (y0..y1).log_scale().with_key_points(b).with_light_points(l);
            draw_in(chart, root, x0..x1, y, (xr, yr), plain)
        }
        (true, true) => {
            let (bx, lx) = log_ticks(x0, x1);
            let (by, ly) = log_ticks(y0, y1);
            let x = (x0..x1)
                .log_scale()
                .with_key_points(bx)
                .with_light_points(lx);
            let y = (y0..y1)
                .log_scale()
                .with_key_points(by)
                .with_light_points(ly);
            draw_in(chart, root, x, y, (xr, yr), plain)
        }
    }
}

/// The ranges in transformed units (log10 on a log axis): (x, y).
type Box2 = ((f64, f64), (f64, f64));

fn draw_in<DB, XS, YS>(
    chart: &Chart,
    root: &DrawingArea<DB, Shift>,
    x_spec: XS,
    y_spec: YS,
    (xr, yr): Box2,
    (plain_x, plain_y): (bool, bool),
) -> Result<(), String>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    XS: AsRangedCoord<Value = f64>,
    YS: AsRangedCoord<Value = f64>,
    XS::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    YS::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let (w, _) = root.dim_in_pixel();
    let (xl, yl) = (chart.x_log, chart.y_log);
    let fx = |v: f64| transform(v, xl);
    let fy = |v: f64| transform(v, yl);
    let back = |p: (f64, f64)| (untransform(p.0, xl), untransform(p.1, yl));
    let has_legend = chart.series.iter().any(|s| !s.label.is_empty())
        || chart.curves.iter().any(|c| !c.label.is_empty());
    let title_h = 52u32;
    draw_rich(
        root,
        &chart.title,
        ((w / 2) as i32, 28),
        24.0,
        true,
        false,
        &BLACK,
    )?;
    let body = root.margin(title_h, 0, 0, 0);
    let (main, legend) = if has_legend {
        body.split_horizontally(w.saturating_sub(LEGEND_WIDTH))
    } else {
        body.split_horizontally(w)
    };
    let mut ctx = ChartBuilder::on(&main)
        .margin(14)
        .x_label_area_size(62)
        .y_label_area_size(92)
        .build_cartesian_2d(x_spec, y_spec)
        .map_err(err)?;
    let xf = move |v: &f64| {
        if xl && !plain_x {
            log_tick_label(*v)
        } else {
            linear_tick_label(*v)
        }
    };
    let yf = move |v: &f64| {
        if yl && !plain_y {
            log_tick_label(*v)
        } else {
            linear_tick_label(*v)
        }
    };
    ctx.configure_mesh()
        .label_style(("sans-serif", 16))
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .x_labels(8)
        .y_labels(8)
        .max_light_lines(4)
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(240, 240, 240))
        .draw()
        .map_err(err)?;
    // Axis labels as rich text, placed from the plotting area's pixel box.
    let (px, py) = ctx.plotting_area().get_pixel_range();
    let (mx, _) = main.get_base_pixel();
    let (rx, ry) = root.get_base_pixel();
    let cx = (px.start + px.end) / 2 - rx;
    draw_rich(
        root,
        &chart.x_label,
        (cx, py.end - ry + 48),
        20.0,
        true,
        false,
        &BLACK,
    )?;
    let cy = (py.start + py.end) / 2 - ry;
    draw_rich(
        root,
        &chart.y_label,
        (mx - rx + 14, cy),
        20.0,
        true,
        true,
        &BLACK,
    )?;
    let inside = |p: &(f64, f64)| p.0 >= xr.0 && p.0 <= xr.1 && p.1 >= yr.0 && p.1 <= yr.1;
    // Bands first, under everything.
    for (polygon, col) in band_polygons(chart, (xr, yr)) {
        ctx.draw_series(std::iter::once(Polygon::new(
            polygon,
            color(col).mix(0.18).filled(),
        )))
        .map_err(err)?;
    }
    for (c, p) in chart.curves.iter().zip(curves_of(chart)) {
        let col = color(c.color);
        for run in clip_polyline(&p, xr, yr) {
            let run: Vec<(f64, f64)> = run.into_iter().map(back).collect();
            if c.dash == Dash::Solid {
                ctx.draw_series(LineSeries::new(run, col.stroke_width(2)))
                    .map_err(err)?;
            } else {
                let px: Vec<BackendCoord> = run
                    .iter()
                    .map(|&q| ctx.backend_coord(&q))
                    .map(|(a, b)| (a - rx, b - ry))
                    .collect();
                stroke_pixels(root, &px, col, c.dash)?;
            }
        }
    }
    for s in &chart.series {
        let col = color(s.color);
        for (k, &(x, y)) in s.points.iter().enumerate() {
            let (Some(tx), Some(ty)) = (fx(x), fy(y)) else {
                continue;
            };
            if !inside(&(tx, ty)) {
                continue;
            }
            let e = s.y_err.get(k).copied().unwrap_or(0.0);
            if e > 0.0 && e.is_finite() {
                let lo = fy(y - e).unwrap_or(yr.0).clamp(yr.0, yr.1);
                let hi = fy(y + e).unwrap_or(yr.1).clamp(yr.0, yr.1);
                let (a, b) = (back((tx, lo)), back((tx, hi)));
                let (pa, pb) = (ctx.backend_coord(&a), ctx.backend_coord(&b));
                draw_error_bar(root, [(pa.0 - rx, pa.1 - ry), (pb.0 - rx, pb.1 - ry)], col)?;
            }
            ctx.draw_series(std::iter::once(marker_element(s.marker, (x, y), col)))
                .map_err(err)?;
        }
    }
    if has_legend {
        let (lx, _) = legend.get_base_pixel();
        draw_legend(chart, root, (lx - rx + 8, py.start - ry + 4))?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// The legend in a column right of the axes, from its top-left pixel `(ox, oy)` of `root`: one
/// row per labelled curve (its dash, over its band's colour when it has one) and series (its
/// marker, with a bar when it has error bars).
fn draw_legend<DB>(
    chart: &Chart,
    root: &DrawingArea<DB, Shift>,
    (ox, oy): BackendCoord,
) -> Result<(), String>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut entries: Vec<(Sample, &str)> = Vec::new();
    for c in &chart.curves {
        if !c.label.is_empty() {
            entries.push((
                Sample::Line(color(c.color), c.dash, !c.band.is_empty()),
                &c.label,
            ));
        }
    }
    for s in &chart.series {
        if !s.label.is_empty() {
            let bars = s.y_err.iter().any(|e| *e > 0.0);
            entries.push((Sample::Marker(s.marker, color(s.color), bars), &s.label));
        }
    }
    let row = 30;
    for (i, (sample, text)) in entries.iter().enumerate() {
        let y = oy + 12 + row * i as i32;
        match sample {
            Sample::Line(col, dash, band) => {
                if *band {
                    root.draw(&Rectangle::new(
                        [(ox, y - 8), (ox + 36, y + 8)],
                        col.mix(0.18).filled(),
                    ))
                    .map_err(err)?;
                }
                stroke_pixels(root, &[(ox, y), (ox + 36, y)], *col, *dash)?;
            }
            Sample::Marker(m, col, bars) => {
                if *bars {
                    root.draw(&PathElement::new(
                        vec![(ox + 18, y - 9), (ox + 18, y + 9)],
                        col.stroke_width(2),
                    ))
                    .map_err(err)?;
                }
                root.draw(&marker_element::<BackendCoord, DB>(*m, (ox + 18, y), *col))
                    .map_err(err)?;
            }
        }
        draw_rich(root, text, (ox + 46, y), 15.0, false, false, &BLACK)?;
    }
    Ok(())
}

/// Each curve's 1-sigma band as a closed polygon in data units with the curve's colour index:
/// clamped to the y range, points outside the x range dropped (ranges in transformed units).
fn band_polygons(chart: &Chart, (xr, yr): Box2) -> Vec<(Vec<(f64, f64)>, usize)> {
    let (xl, yl) = (chart.x_log, chart.y_log);
    let back = |p: (f64, f64)| (untransform(p.0, xl), untransform(p.1, yl));
    let clamp = |v: f64| v.clamp(yr.0, yr.1);
    let mut out = Vec::new();
    for c in chart.curves.iter().filter(|c| !c.band.is_empty()) {
        let mut upper = Vec::new();
        let mut lower = Vec::new();
        for &(x, lo, hi) in &c.band {
            let (Some(tx), Some(thi)) = (transform(x, xl), transform(hi, yl)) else {
                continue;
            };
            if tx < xr.0 || tx > xr.1 {
                continue;
            }
            let tlo = transform(lo, yl).unwrap_or(yr.0);
            upper.push(back((tx, clamp(thi))));
            lower.push(back((tx, clamp(tlo))));
        }
        if upper.len() >= 2 {
            lower.reverse();
            upper.extend(lower);
            out.push((upper, c.color));
        }
    }
    out
}

/// A vertical error bar with 10-pixel caps from pixel `pa` to pixel `pb` of `root`.
fn draw_error_bar<DB>(
    root: &DrawingArea<DB, Shift>,
    [pa, pb]: [BackendCoord; 2],
    col: RGBColor,
) -> Result<(), String>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    let line = col.stroke_width(2);
    for seg in [
        vec![pa, pb],
        vec![(pa.0 - 5, pa.1), (pa.0 + 5, pa.1)],
        vec![(pb.0 - 5, pb.1), (pb.0 + 5, pb.1)],
    ] {
        root.draw(&PathElement::new(seg, line))
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The curves' points in transformed units.
fn curves_of(chart: &Chart) -> Vec<Vec<(f64, f64)>> {
    chart
        .curves
        .iter()
        .map(|c| {
            c.points
                .iter()
                .filter_map(|&(x, y)| {
                    Some((transform(x, chart.x_log)?, transform(y, chart.y_log)?))
                })
                .collect()
        })
        .collect()
}

/// Clips a polyline to the box `xr` x `yr` (Liang-Barsky per segment) and returns the visible
/// runs, each a polyline of at least two points.
fn clip_polyline(p: &[(f64, f64)], xr: (f64, f64), yr: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for w in p.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        let (dx, dy) = (x1 - x0, y1 - y0);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        let mut visible = true;
        for (pk, qk) in [
            (-dx, x0 - xr.0),
            (dx, xr.1 - x0),
            (-dy, y0 - yr.0),
            (dy, yr.1 - y0),
        ] {
            if pk == 0.0 {
                if qk < 0.0 {
                    visible = false;
                }
            } else {
                let t = qk / pk;
                if pk < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
        if !visible || t0 > t1 {
            if cur.len() >= 2 {
                runs.push(std::mem::take(&mut cur));
            }
            cur.clear();
            continue;
        }
        let a = if t0 == 0.0 {
            w[0]
        } else {
            (x0 + t0 * dx, y0 + t0 * dy)
        };
        let b = if t1 == 1.0 {
            w[1]
        } else {
            (x0 + t1 * dx, y0 + t1 * dy)
        };
        if cur.last() != Some(&a) {
            if cur.len() >= 2 {
                runs.push(std::mem::take(&mut cur));
            }
            cur = vec![a];
        }
        cur.push(b);
        if t1 < 1.0 {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if cur.len() >= 2 {
        runs.push(cur);
    }
    runs
}

/// The element type of every marker: a filled polygon and two strokes around a point, so that
/// all marker shapes share one concrete type (no dynamic dispatch).
type MarkerElement<C, DB> = plotters::element::ComposedElement<
    C,
    DB,
    Polygon<BackendCoord>,
    plotters::element::ComposedElement<
        BackendCoord,
        DB,
        PathElement<BackendCoord>,
        PathElement<BackendCoord>,
    >,
>;

fn marker_element<C: Clone, DB: DrawingBackend>(
    m: Marker,
    at: C,
    col: RGBColor,
) -> MarkerElement<C, DB> {
    let filled = col.filled();
    let line = col.stroke_width(2);
    let none = TRANSPARENT.filled();
    let ring = |r: f64, n: usize| -> Vec<BackendCoord> {
        (0..=n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                ((r * a.cos()).round() as i32, (r * a.sin()).round() as i32)
            })
            .collect()
    };
    let square = vec![(-5, -5), (5, -5), (5, 5), (-5, 5), (-5, -5)];
    let (poly, poly_style, a, b): (
        Vec<BackendCoord>,
        ShapeStyle,
        Vec<BackendCoord>,
        Vec<BackendCoord>,
    ) = match m {
        Marker::Circle => (ring(5.5, 16), filled, vec![], vec![]),
        Marker::HollowCircle => (vec![], none, ring(5.5, 16), vec![]),
        Marker::Triangle => (vec![(0, -7), (6, 4), (-6, 4)], filled, vec![], vec![]),
        Marker::Square => (square, filled, vec![], vec![]),
        Marker::HollowSquare => (vec![], none, square, vec![]),
        Marker::Cross => (vec![], none, vec![(-5, -5), (5, 5)], vec![(-5, 5), (5, -5)]),
        Marker::Plus => (vec![], none, vec![(-6, 0), (6, 0)], vec![(0, -6), (0, 6)]),
    };
    EmptyElement::at(at)
        + Polygon::new(poly, poly_style)
        + PathElement::new(a, line)
        + PathElement::new(b, line)
}

/// Size of one panel, px (width, height).
pub const PANEL_SIZE: (u32, u32) = (1200, 750);

/// Writes `chart` to `stem.png` (1200x750) and `stem.svg`; returns both paths.
pub fn render(chart: &Chart, stem: &Path) -> Result<(PathBuf, PathBuf), PlotError> {
    render_panels(std::slice::from_ref(chart), stem)
}

/// Writes `charts` as panels one above the other (each 1200x750) to `stem.png` and
/// `stem.svg`; returns both paths.
pub fn render_panels(charts: &[Chart], stem: &Path) -> Result<(PathBuf, PathBuf), PlotError> {
    register_fonts();
    let empty = |c: &Chart| {
        c.series.iter().all(|s| s.points.is_empty()) && c.curves.iter().all(|c| c.points.is_empty())
    };
    if let Some(c) = charts.iter().find(|c| empty(c)) {
        return Err(PlotError::NoData(plain_text(&c.title)));
    }
    if charts.is_empty() {
        return Err(PlotError::NoData(stem.display().to_string()));
    }
    if let Some(dir) = stem.parent()
        && !dir.as_os_str().is_empty()
    {
        std::fs::create_dir_all(dir).map_err(|e| PlotError::Draw {
            path: dir.to_path_buf(),
            message: e.to_string(),
        })?;
    }
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let size = (PANEL_SIZE.0, PANEL_SIZE.1 * charts.len() as u32);
    fn all<DB: DrawingBackend>(charts: &[Chart], root: DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let areas = root.split_evenly((charts.len(), 1));
        for (c, a) in charts.iter().zip(&areas) {
            draw(c, a)?;
        }
        Ok(())
    }
    all(charts, BitMapBackend::new(&png, size).into_drawing_area()).map_err(|message| {
        PlotError::Draw {
            path: png.clone(),
            message,
        }
    })?;
    all(charts, SVGBackend::new(&svg, size).into_drawing_area()).map_err(|message| {
        PlotError::Draw {
            path: svg.clone(),
            message,
        }
    })?;
    Ok((png, svg))
}

/// Checks that `bytes` is a PNG that decodes, returning its (width, height). Used by the tests.
#[cfg(test)]
pub(crate) fn decode_png(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().expect("PNG header decodes");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG image data decodes");
    // A figure is not blank: some pixels differ from the white background.
    assert!(buf.iter().any(|&b| b < 200), "PNG is blank");
    (info.width, info.height)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_marker_and_log_axes_render_to_png_and_svg() {
        let dir = tempfile::tempdir().unwrap();
        let markers = [
            Marker::Circle,
            Marker::HollowCircle,
            Marker::Triangle,
            Marker::Square,
            Marker::HollowSquare,
            Marker::Cross,
            Marker::Plus,
        ];
        let mut c = Chart::new("Test chart", "x label", "y label");
        c.x_log = true;
        c.y_log = true;
        for (i, m) in markers.iter().enumerate() {
            c.series.push(Series {
                label: format!("series {i}"),
                marker: *m,
                color: i,
                points: vec![(1.0 + i as f64, 10f64.powi(i as i32)), (-1.0, 3.0)],
                ..Series::default()
            });
        }
        c.curves.push(Curve {
            label: "fit, τ_{f}^{2}".into(),
            dash: Dash::Dashed,
            color: usize::MAX,
            points: (1..100)
                .map(|k| (k as f64 * 0.1, (k as f64).powi(3)))
                .collect(),
            band: (1..100)
                .map(|k| {
                    (
                        k as f64 * 0.1,
                        0.5 * (k as f64).powi(3),
                        2.0 * (k as f64).powi(3),
                    )
                })
                .collect(),
        });
        c.curves.push(Curve {
            label: "dotted".into(),
            dash: Dash::Dotted,
            color: 1,
            points: vec![(1.0, 1.0), (5.0, 1e5)],
            ..Curve::default()
        });
        c.series[0].y_err = vec![0.5, 0.0];
        let (png, svg) = render(&c, &dir.path().join("sub/fig")).unwrap();
        assert_eq!(decode_png(&std::fs::read(&png).unwrap()), PANEL_SIZE);
        let s = std::fs::read_to_string(&svg).unwrap();
        assert!(s.trim_start().starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        assert!(s.contains("series 6") && s.contains("x label") && s.contains("Test chart"));
        // Rich text: the subscript is its own text element; the decade ticks are 10ⁿ.
        assert!(
            s.contains("\nfit, τ\n") && s.contains("\nf\n") && s.contains("10⁴"),
            "{s}"
        );
        assert!(!s.contains("_{"));
    }

    #[test]
    fn empty_chart_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let c = Chart::new("Nothing", "x", "y");
        let e = render(&c, &dir.path().join("f")).unwrap_err().to_string();
        assert_eq!(e, "Nothing: nothing to plot (no finite data point)");
    }

    #[test]
    fn polylines_are_clipped_to_the_box() {
        let runs = clip_polyline(&[(0.0, 0.0), (2.0, 2.0)], (0.0, 1.0), (0.0, 1.0));
        assert_eq!(runs, vec![vec![(0.0, 0.0), (1.0, 1.0)]]);
        let runs = clip_polyline(
            &[(-1.0, 0.5), (0.5, 0.5), (0.5, 3.0), (0.7, 3.0), (0.7, 0.2)],
            (0.0, 1.0),
            (0.0, 1.0),
        );
        assert_eq!(
            runs,
            vec![
                vec![(0.0, 0.5), (0.5, 0.5), (0.5, 1.0)],
                vec![(0.7, 1.0), (0.7, 0.2)]
            ]
        );
    }

    #[test]
    fn tick_labels() {
        assert_eq!(log_tick_label(100.0), "10²");
        assert_eq!(log_tick_label(1e-3), "10⁻³");
        assert_eq!(log_tick_label(2e5), "2×10⁵");
        assert_eq!(log_tick_label(850.0), "850");
        assert_eq!(linear_tick_label(0.25), "0.25");
        assert_eq!(linear_tick_label(3.0), "3");
        assert_eq!(linear_tick_label(2e-4), "2×10⁻⁴");
    }

    #[test]
    fn log_ticks_are_decades_or_readable_multiples() {
        // Five decades: labelled decades, minor lines at 2-9 x 10^n.
        let (b, l) = log_ticks(0.5, 2e4);
        assert_eq!(b, vec![1.0, 10.0, 100.0, 1000.0, 1e4]);
        assert!(l.contains(&2.0) && l.contains(&9000.0) && !l.contains(&10.0));
        // Under one decade (the regime map's axis): no 8.51e2, 8.71e2, ... but round values.
        let (b, _) = log_ticks(830.0, 1000.0);
        assert!(b.len() >= 3, "{b:?}");
        for v in &b {
            assert_eq!(v % 25.0, 0.0, "{b:?}");
        }
        let (b, l) = log_ticks(1.5, 60.0);
        assert_eq!(b, vec![2.0, 5.0, 10.0, 20.0, 50.0]);
        assert!(l.contains(&3.0));
    }

    #[test]
    fn rich_text_pieces() {
        assert_eq!(
            rich_pieces("t_{br} / τ_{f}"),
            vec![
                ("t".to_string(), Level::Normal),
                ("br".to_string(), Level::Sub),
                (" / τ".to_string(), Level::Normal),
                ("f".to_string(), Level::Sub)
            ]
        );
        assert_eq!(plain_text("u_{rms}^{2} (a_b)"), "urms2 (a_b)");
    }
}
