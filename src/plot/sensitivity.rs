//! Figure 12: total-effect Sobol indices as bars, one panel per QoI and Ad (one bar per input,
//! grouped by cohesion law), or per QoI for the model's inputs; PNG and SVG.

use super::chart::{PlotError, draw_rich, register_fonts};
use crate::calibrate::sensitivity::{GroupResult, ModelInput, ModelSensitivity, Qoi};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontTransform;
use std::path::{Path, PathBuf};

/// One bar.
#[derive(Debug, Clone, PartialEq)]
pub struct Bar {
    /// The index.
    pub value: f64,
    /// One standard error (drawn as a whisker), if known.
    pub error: Option<f64>,
    /// Colour index into [`BAR_COLOURS`].
    pub color: usize,
    /// Text drawn above the bar instead of its value (e.g. "1 level").
    pub note: Option<String>,
}

/// Bars side by side under one x label.
#[derive(Debug, Clone, PartialEq)]
pub struct BarGroup {
    /// The x label.
    pub label: String,
    /// The bars.
    pub bars: Vec<Bar>,
}

/// One panel.
#[derive(Debug, Clone, PartialEq)]
pub struct BarPanel {
    /// Caption.
    pub title: String,
    /// y-axis label.
    pub y_label: String,
    /// The groups, left to right.
    pub groups: Vec<BarGroup>,
}

/// A figure: panels in rows of `columns`, one legend above them.
#[derive(Debug, Clone, PartialEq)]
pub struct BarFigure {
    /// Title at the top.
    pub title: String,
    /// Panels per row.
    pub columns: usize,
    /// Width of one panel in pixels.
    pub panel_width: u32,
    /// The panels, row by row.
    pub panels: Vec<BarPanel>,
    /// Legend entries (text, colour index); empty: no legend.
    pub legend: Vec<(String, usize)>,
}

/// The paper's colours for k, e, coupling and fluid torque (blue, orange, yellow, purple),
/// then more for other inputs.
pub const BAR_COLOURS: [RGBColor; 8] = [
    RGBColor(0, 114, 189),
    RGBColor(217, 83, 25),
    RGBColor(237, 177, 32),
    RGBColor(126, 47, 142),
    RGBColor(119, 172, 48),
    RGBColor(77, 190, 238),
    RGBColor(162, 20, 47),
    RGBColor(110, 110, 110),
];

const PANEL_HEIGHT: u32 = 430;
/// Height of the title band, and of the title with the legend under it.
const HEADER: u32 = 44;
const HEADER_LEGEND: u32 = 90;
/// Height of a panel's caption.
const CAPTION: u32 = 34;

/// The header's height for `f`.
fn header_height(f: &BarFigure) -> u32 {
    if f.legend.is_empty() {
        HEADER
    } else {
        HEADER_LEGEND
    }
}

/// A QoI as rich text (`_{}` subscripts, Greek), for captions.
pub fn qoi_label(q: Qoi) -> &'static str {
    match q {
        Qoi::TBr => "t_{br} / τ_{f} through (A3)",
        Qoi::Rate => "Ṅ_{c} τ_{p}",
        Qoi::Regime => "regime (0, 1, 2)",
    }
}

/// A model input's symbol as rich text, for the bar labels.
pub fn input_symbol(i: ModelInput) -> &'static str {
    match i {
        ModelInput::CF => "C_{F}",
        ModelInput::CK => "C_{k}",
        ModelInput::CD => "C_{d}",
        ModelInput::CB => "C_{b}",
        ModelInput::Hamaker => "A",
        ModelInput::URms => "u_{rms}",
        ModelInput::Eta => "η",
        ModelInput::ParticleDiameter => "d_{p}",
        ModelInput::ParticleDensity => "ρ_{p}",
        ModelInput::AggregateDiameter => "D",
        ModelInput::SolidFraction => "φ",
    }
}

fn value_text(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() < 0.01 {
        format!("{v:.1e}")
    } else {
        format!("{v:.2}")
    }
}

fn draw_panel<DB: DrawingBackend>(p: &BarPanel, area: &DrawingArea<DB, Shift>) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let n = p.groups.len().max(1);
    let top = p
        .groups
        .iter()
        .flat_map(|g| g.bars.iter().map(|b| b.value + b.error.unwrap_or(0.0)))
        .filter(|v| v.is_finite())
        .fold(1.0f64, f64::max);
    let y_max = 1.3 * top;
    // Caption, y label and group labels are rich text (subscripts, Greek), drawn by hand.
    let (caption, area) = area.split_vertically(CAPTION);
    let (w, _) = caption.dim_in_pixel();
    draw_rich(
        &caption,
        &p.title,
        (w as i32 / 2, CAPTION as i32 / 2),
        20.0,
        true,
        false,
        &BLACK,
    )?;
    let (_, h) = area.dim_in_pixel();
    draw_rich(
        &area,
        &p.y_label,
        (14, h as i32 / 2),
        17.0,
        true,
        true,
        &BLACK,
    )?;
    let mut ctx = ChartBuilder::on(&area)
        .margin(12)
        .margin_left(28)
        .x_label_area_size(36)
        .y_label_area_size(52)
        .build_cartesian_2d(-0.5..n as f64 - 0.5, 0.0..y_max)
        .map_err(err)?;
    ctx.configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .label_style(("sans-serif", 14))
        .y_labels(6)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    // The group labels under the axis, centred on their groups.
    let base = area.get_base_pixel();
    for (c, g) in p.groups.iter().enumerate() {
        let (x, y) = ctx.backend_coord(&(c as f64, 0.0));
        draw_rich(
            &area,
            &g.label,
            (x - base.0, y - base.1 + 16),
            15.0,
            true,
            false,
            &BLACK,
        )?;
    }
    let label_font = ("sans-serif", 12)
        .into_font()
        .transform(FontTransform::Rotate270)
        .color(&BLACK);
    for (c, g) in p.groups.iter().enumerate() {
        let m = g.bars.len().max(1) as f64;
        let w = 0.8 / m;
        for (k, b) in g.bars.iter().enumerate() {
            let x0 = c as f64 - 0.4 + k as f64 * w + 0.08 * w;
            let x1 = c as f64 - 0.4 + (k + 1) as f64 * w - 0.08 * w;
            let v = if b.value.is_finite() {
                b.value.max(0.0)
            } else {
                0.0
            };
            let col = BAR_COLOURS[b.color % BAR_COLOURS.len()];
            ctx.draw_series(std::iter::once(Rectangle::new(
                [(x0, 0.0), (x1, v)],
                col.filled(),
            )))
            .map_err(err)?;
            let xm = 0.5 * (x0 + x1);
            let mut tip = v;
            if let Some(e) = b.error.filter(|e| e.is_finite() && *e > 0.0) {
                tip = v + e;
                ctx.draw_series(std::iter::once(PathElement::new(
                    vec![(xm, (v - e).max(0.0)), (xm, v + e)],
                    BLACK.stroke_width(1),
                )))
                .map_err(err)?;
            }
            let text = b.note.clone().unwrap_or_else(|| value_text(b.value));
            ctx.draw_series(std::iter::once(Text::new(
                text,
                (xm - 0.01 * n as f64, tip + 0.02 * y_max),
                label_font.clone(),
            )))
            .map_err(err)?;
        }
    }
    Ok(())
}

fn draw<DB: DrawingBackend>(f: &BarFigure, root: &DrawingArea<DB, Shift>) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let (header, body) = root.split_vertically(header_height(f));
    header
        .draw(&Text::new(
            f.title.clone(),
            (16, 12),
            ("sans-serif", 22).into_font().color(&BLACK),
        ))
        .map_err(err)?;
    let mut x = 16;
    for (label, c) in &f.legend {
        let col = BAR_COLOURS[c % BAR_COLOURS.len()];
        header
            .draw(&Rectangle::new([(x, 52), (x + 16, 68)], col.filled()))
            .map_err(err)?;
        header
            .draw(&Text::new(
                label.clone(),
                (x + 22, 51),
                ("sans-serif", 16).into_font().color(&BLACK),
            ))
            .map_err(err)?;
        x += 40 + 9 * label.len() as i32;
    }
    let cols = f.columns.max(1);
    let rows = f.panels.len().div_ceil(cols).max(1);
    for (p, area) in f.panels.iter().zip(body.split_evenly((rows, cols))) {
        draw_panel(p, &area)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Writes `fig` to `stem.png` and `stem.svg`; returns both paths.
pub fn render_bars(fig: &BarFigure, stem: &Path) -> Result<(PathBuf, PathBuf), PlotError> {
    register_fonts();
    if fig.panels.iter().all(|p| p.groups.is_empty()) {
        return Err(PlotError::NoData(fig.title.clone()));
    }
    if let Some(dir) = stem.parent()
        && !dir.as_os_str().is_empty()
    {
        std::fs::create_dir_all(dir).map_err(|e| PlotError::Draw {
            path: dir.to_path_buf(),
            message: e.to_string(),
        })?;
    }
    let cols = fig.columns.max(1);
    let rows = fig.panels.len().div_ceil(cols).max(1) as u32;
    let size = (
        fig.panel_width * cols as u32,
        header_height(fig) + rows * PANEL_HEIGHT,
    );
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        draw(fig, &root).map_err(|message| PlotError::Draw {
            path: png.clone(),
            message,
        })?;
    }
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        draw(fig, &root).map_err(|message| PlotError::Draw {
            path: svg.clone(),
            message,
        })?;
    }
    Ok((png, svg))
}

/// Figure 12 from a dataset's results: a row of panels per Ad, a panel per QoI, a group of bars
/// per cohesion law, a bar per input (k blue, e orange, coupling yellow, fluid torque purple).
/// An input with one level in a group is marked "1 level"; a group whose QoI has no variance
/// is labelled "Var = 0".
pub fn dataset_figure(results: &[GroupResult]) -> BarFigure {
    let mut ads: Vec<f64> = results.iter().map(|r| r.ad).collect();
    ads.sort_by(f64::total_cmp);
    ads.dedup();
    let mut qois: Vec<Qoi> = results.iter().map(|r| r.qoi).collect();
    qois.sort();
    qois.dedup();
    let mut panels = Vec::new();
    for &ad in &ads {
        for &q in &qois {
            let letter = (b'a' + panels.len() as u8 % 26) as char;
            let groups = results
                .iter()
                .filter(|r| r.ad == ad && r.qoi == q)
                .map(|r| BarGroup {
                    label: if r.zero_variance {
                        format!("{} (Var = 0)", r.cohesion.as_str())
                    } else {
                        r.cohesion.as_str().to_string()
                    },
                    bars: r
                        .inputs
                        .iter()
                        .enumerate()
                        .map(|(i, x)| Bar {
                            value: x.total,
                            error: None,
                            color: i,
                            note: x.single_level.then(|| "1 level".to_string()),
                        })
                        .collect(),
                })
                .collect();
            panels.push(BarPanel {
                title: format!("({letter}) {}, Ad = {ad}", qoi_label(q)),
                y_label: "total-effect index S_{T}".into(),
                groups,
            });
        }
    }
    BarFigure {
        title: "Total-effect Sobol indices (A2), normalised by Var(QoI) (figure 12)".into(),
        columns: qois.len().max(1),
        panel_width: 620,
        panels,
        legend: vec![
            ("spring stiffness k".into(), 0),
            ("restitution e".into(), 1),
            ("two-way coupling".into(), 2),
            ("fluid torque".into(), 3),
        ],
    }
}

/// The model's indices: a panel per QoI, a bar per input with its standard error.
pub fn model_figure(m: &ModelSensitivity) -> BarFigure {
    let panels = m
        .results
        .iter()
        .enumerate()
        .map(|(k, (q, r))| BarPanel {
            title: format!("({}) {}", (b'a' + k as u8 % 26) as char, qoi_label(*q)),
            y_label: "total-effect index S_{T}".into(),
            groups: m
                .inputs
                .iter()
                .enumerate()
                .map(|(i, (input, range))| BarGroup {
                    label: input_symbol(*input).to_string(),
                    bars: vec![Bar {
                        value: r.total[i],
                        error: Some(r.standard_error[i]),
                        color: 0,
                        note: range.is_degenerate().then(|| "fixed".to_string()),
                    }],
                })
                .collect(),
        })
        .collect();
    BarFigure {
        title: format!(
            "G-TAB total-effect Sobol indices (Jansen, N = {}, {} predictions)",
            m.samples, m.evaluations
        ),
        columns: m.results.len().max(1),
        panel_width: 40 * m.inputs.len().max(8) as u32 + 120,
        panels,
        legend: vec![],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bars_render_to_png_and_svg() {
        let dir = tempfile::tempdir().unwrap();
        let bar = |v: f64, c: usize| Bar {
            value: v,
            error: Some(0.02),
            color: c,
            note: None,
        };
        let fig = BarFigure {
            title: "Bars".into(),
            columns: 2,
            panel_width: 500,
            panels: vec![
                BarPanel {
                    title: "(a) one".into(),
                    y_label: "S_T".into(),
                    groups: vec![BarGroup {
                        label: "gu".into(),
                        bars: vec![bar(3e-4, 0), bar(0.9, 2)],
                    }],
                },
                BarPanel {
                    title: "(b) two".into(),
                    y_label: "S_T".into(),
                    groups: vec![],
                },
            ],
            legend: vec![("k".into(), 0), ("coupling".into(), 2)],
        };
        let (png, svg) = render_bars(&fig, &dir.path().join("f")).unwrap();
        let (w, h) = crate::plot::chart::decode_png(&std::fs::read(png).unwrap());
        assert_eq!((w, h), (1000, HEADER_LEGEND + PANEL_HEIGHT));
        let s = std::fs::read_to_string(svg).unwrap();
        assert!(s.contains("(a) one") && s.contains("coupling") && s.contains("3.0e-4"));
        // without a legend the header is the title's band only
        let bare = BarFigure {
            legend: vec![],
            ..fig
        };
        let (png, _) = render_bars(&bare, &dir.path().join("g")).unwrap();
        let (_, h) = crate::plot::chart::decode_png(&std::fs::read(png).unwrap());
        assert_eq!(h, HEADER + PANEL_HEIGHT);
    }

    #[test]
    fn labels_are_rich_text_with_greek_and_subscripts() {
        assert_eq!(input_symbol(ModelInput::URms), "u_{rms}");
        assert_eq!(input_symbol(ModelInput::Eta), "η");
        assert_eq!(
            crate::plot::chart::plain_text(qoi_label(Qoi::Rate)),
            "Ṅc τp"
        );
        for i in ModelInput::ALL {
            assert!(!input_symbol(i).is_empty());
        }
    }
}
