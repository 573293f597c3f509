//! A small chart description (scatter series, curves, reference lines) and its rendering to PNG
//! and SVG with plotters. The figure builders in [`super::figures`] only fill a [`Chart`].
//!
//! Logarithmic axes are drawn as linear axes of log10 values with `10^k`-style tick labels, so
//! one code path serves both (non-positive values are dropped on a log axis).

use plotters::coord::Shift;
use plotters::prelude::*;
/// Pixel coordinates of the backend.
type BackendCoord = (i32, i32);
use std::path::{Path, PathBuf};

/// Marker shape of a scatter series.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// Filled circle.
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
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Marker shape.
    pub marker: Marker,
    /// Colour index into the palette.
    pub color: usize,
    /// Data points (x, y).
    pub points: Vec<(f64, f64)>,
}

/// A curve (polyline).
#[derive(Debug, Clone)]
pub struct Curve {
    /// Legend text (empty: not in the legend).
    pub label: String,
    /// Dashed rather than solid.
    pub dashed: bool,
    /// Colour index into the palette (`usize::MAX` = black).
    pub color: usize,
    /// Points (x, y), in drawing order.
    pub points: Vec<(f64, f64)>,
}

/// What to draw.
#[derive(Debug, Clone)]
pub struct Chart {
    /// Caption above the plot.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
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

/// Number of colours in the palette (series beyond it repeat the colours).
pub const PALETTE_SIZE: usize = 8;

/// Colour-blind-safe palette (Okabe-Ito).
const PALETTE: [RGBColor; PALETTE_SIZE] = [
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(120, 120, 120),
    RGBColor(240, 228, 66),
];

fn color(i: usize) -> RGBColor {
    if i == usize::MAX {
        BLACK
    } else {
        PALETTE[i % PALETTE.len()]
    }
}

/// Registers the embedded DejaVu fonts as "sans-serif" (idempotent). plotters with the ab_glyph
/// feature has no system fonts: without this, drawing text fails with FontUnavailable.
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
    let span = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
    let m = 0.06 * span;
    Some((lo - m, hi + m))
}

fn tick_label(v: f64, log: bool) -> String {
    if log {
        if (v - v.round()).abs() < 1e-9 {
            format!("1e{}", v.round() as i64)
        } else {
            format!("{:.2e}", 10f64.powf(v))
        }
    } else if v != 0.0 && (v.abs() >= 1e4 || v.abs() < 1e-2) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" { "0".into() } else { s.to_string() }
    }
}

fn draw<DB: DrawingBackend>(chart: &Chart, root: &DrawingArea<DB, Shift>) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let pts = |log_x: bool, log_y: bool, p: &[(f64, f64)]| -> Vec<(f64, f64)> {
        p.iter()
            .filter_map(|&(x, y)| Some((transform(x, log_x)?, transform(y, log_y)?)))
            .collect()
    };
    let series: Vec<Vec<(f64, f64)>> = chart
        .series
        .iter()
        .map(|s| pts(chart.x_log, chart.y_log, &s.points))
        .collect();
    let curves: Vec<Vec<(f64, f64)>> = chart
        .curves
        .iter()
        .map(|c| pts(chart.x_log, chart.y_log, &c.points))
        .collect();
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
    let mut ctx = ChartBuilder::on(root)
        .caption(&chart.title, ("sans-serif", 26))
        .margin(18)
        .x_label_area_size(56)
        .y_label_area_size(86)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(err)?;
    let (xl, yl) = (chart.x_log, chart.y_log);
    let xf = move |v: &f64| tick_label(*v, xl);
    let yf = move |v: &f64| tick_label(*v, yl);
    ctx.configure_mesh()
        .x_desc(&chart.x_label)
        .y_desc(&chart.y_label)
        .axis_desc_style(("sans-serif", 20))
        .label_style(("sans-serif", 16))
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .x_labels(8)
        .y_labels(8)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    let inside = |p: &(f64, f64)| p.0 >= xr.0 && p.0 <= xr.1 && p.1 >= yr.0 && p.1 <= yr.1;
    for (c, p) in chart.curves.iter().zip(&curves) {
        let col = color(c.color);
        let style = col.stroke_width(2);
        // Clip the curve to the plot area (plotters does not clip), segment by segment.
        for (k, run) in clip_polyline(p, xr, yr).into_iter().enumerate() {
            let anno = if c.dashed {
                ctx.draw_series(DashedLineSeries::new(run, 8, 6, style))
                    .map_err(err)?
            } else {
                ctx.draw_series(LineSeries::new(run, style)).map_err(err)?
            };
            if k == 0 && !c.label.is_empty() {
                anno.label(c.label.clone()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2))
                });
            }
        }
    }
    for (s, p) in chart.series.iter().zip(&series) {
        let col = color(s.color);
        let p: Vec<(f64, f64)> = p.iter().copied().filter(inside).collect();
        let marker = s.marker;
        let anno = ctx
            .draw_series(p.iter().map(|&xy| marker_element(marker, xy, col)))
            .map_err(err)?;
        anno.label(s.label.clone())
            .legend(move |(x, y)| marker_element(marker, (x + 10, y), col));
    }
    if chart.series.iter().any(|s| !s.label.is_empty())
        || chart.curves.iter().any(|c| !c.label.is_empty())
    {
        ctx.configure_series_labels()
            .label_font(("sans-serif", 15))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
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

/// Writes `chart` to `stem.png` (1000x750) and `stem.svg`; returns both paths.
pub fn render(chart: &Chart, stem: &Path) -> Result<(PathBuf, PathBuf), PlotError> {
    register_fonts();
    if chart.series.iter().all(|s| s.points.is_empty())
        && chart.curves.iter().all(|c| c.points.is_empty())
    {
        return Err(PlotError::NoData(chart.title.clone()));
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
    let size = (1000u32, 750u32);
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        draw(chart, &root).map_err(|message| PlotError::Draw {
            path: png.clone(),
            message,
        })?;
    }
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        draw(chart, &root).map_err(|message| PlotError::Draw {
            path: svg.clone(),
            message,
        })?;
    }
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
            });
        }
        c.curves.push(Curve {
            label: "fit".into(),
            dashed: true,
            color: usize::MAX,
            points: (1..100)
                .map(|k| (k as f64 * 0.1, (k as f64).powi(3)))
                .collect(),
        });
        let (png, svg) = render(&c, &dir.path().join("sub/fig")).unwrap();
        assert_eq!(decode_png(&std::fs::read(&png).unwrap()), (1000, 750));
        let s = std::fs::read_to_string(&svg).unwrap();
        assert!(s.trim_start().starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        assert!(s.contains("series 6") && s.contains("x label") && s.contains("Test chart"));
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
        assert_eq!(tick_label(2.0, true), "1e2");
        assert_eq!(tick_label(3.5, true), "3.16e3");
        assert_eq!(tick_label(0.25, false), "0.25");
        assert_eq!(tick_label(3.0, false), "3");
        assert_eq!(tick_label(2e-4, false), "2.0e-4");
    }
}
