//! A small description of line figures (panels of series, shaded bands, marker lines) and
//! their rendering with plotters to SVG text and PNG files.

use super::font::FAMILY;
use plotters::coord::Shift;
use plotters::element::ComposedElement;
use plotters::prelude::*;
use std::path::Path;

/// Colours used across the report: the Okabe–Ito palette, whose colours stay distinct
/// for the common forms of colour blindness.
pub(crate) mod palette {
    use plotters::style::RGBColor;
    pub const BLUE: RGBColor = RGBColor(0, 114, 178);
    pub const SKY: RGBColor = RGBColor(86, 180, 233);
    pub const GREEN: RGBColor = RGBColor(0, 158, 115);
    /// Okabe–Ito vermillion.
    pub const RED: RGBColor = RGBColor(213, 94, 0);
    /// Okabe–Ito reddish purple.
    pub const PURPLE: RGBColor = RGBColor(204, 121, 167);
    pub const GRAY: RGBColor = RGBColor(110, 110, 110);
    pub const BLACK: RGBColor = RGBColor(20, 20, 20);
}

/// How a series' line is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Stroke {
    Solid,
    Dashed,
}

/// One named curve.
#[derive(Debug, Clone)]
pub(crate) struct Series {
    pub name: String,
    pub color: RGBColor,
    pub points: Vec<(f64, f64)>,
    pub stroke: Stroke,
    pub width: u32,
}

impl Series {
    pub fn line(name: &str, color: RGBColor, points: Vec<(f64, f64)>) -> Series {
        Series {
            name: name.into(),
            color,
            points,
            stroke: Stroke::Solid,
            width: 2,
        }
    }
    pub fn dashed(mut self) -> Series {
        self.stroke = Stroke::Dashed;
        self
    }
    pub fn width(mut self, w: u32) -> Series {
        self.width = w;
        self
    }
}

/// A shaded interval of the x axis (e.g. the elbow's active window).
#[derive(Debug, Clone)]
pub(crate) struct Band {
    pub x0: f64,
    pub x1: f64,
    pub label: String,
    pub color: RGBColor,
}

/// A horizontal (or vertical) reference line; a labelled one enters the legend.
#[derive(Debug, Clone)]
pub(crate) struct Mark {
    pub value: f64,
    pub label: Option<String>,
    pub color: RGBColor,
}

impl Mark {
    pub fn new(value: f64, label: Option<&str>, color: RGBColor) -> Mark {
        Mark {
            value,
            label: label.map(str::to_string),
            color,
        }
    }
}

/// One chart: axes with units, its curves and references.
#[derive(Debug, Clone)]
pub(crate) struct Panel {
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub bands: Vec<Band>,
    pub hlines: Vec<Mark>,
    pub vlines: Vec<Mark>,
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    pub legend: SeriesLabelPosition,
}

impl Panel {
    pub fn new(x_label: &str, y_label: &str) -> Panel {
        Panel {
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            bands: Vec::new(),
            hlines: Vec::new(),
            vlines: Vec::new(),
            x_range: None,
            y_range: None,
            legend: SeriesLabelPosition::UpperRight,
        }
    }
}

/// A figure: a title over one or more panels stacked vertically.
#[derive(Debug, Clone)]
pub(crate) struct Figure {
    /// File stem, e.g. `fig03_hub_torque`.
    pub name: String,
    pub title: String,
    /// One or two sentences for the HTML page.
    pub caption: String,
    pub panels: Vec<Panel>,
    /// Relative heights of the panels (same length as `panels`; empty: equal).
    pub heights: Vec<u32>,
    pub size: (u32, u32),
}

/// Largest number of points drawn per series (longer series are thinned evenly).
const MAX_POINTS: usize = 1500;

fn thin(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    if pts.len() <= MAX_POINTS {
        return pts;
    }
    let step = pts.len().div_ceil(MAX_POINTS);
    let mut out: Vec<(f64, f64)> = pts.iter().step_by(step).copied().collect();
    if let Some(last) = pts.last() {
        if out.last() != Some(last) {
            out.push(*last);
        }
    }
    out
}

fn span(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo <= hi).then_some((lo, hi))
}

fn widen((lo, hi): (f64, f64), pad: f64) -> (f64, f64) {
    let w = hi - lo;
    if w <= 1e-12 * (1.0 + lo.abs().max(hi.abs())) {
        let d = if lo.abs() > 0.0 { 0.1 * lo.abs() } else { 1.0 };
        return (lo - d, hi + d);
    }
    (lo - pad * w, hi + pad * w)
}

fn ranges(p: &Panel) -> ((f64, f64), (f64, f64)) {
    let x = p.x_range.unwrap_or_else(|| {
        let xs = p
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|q| q.0))
            .chain(p.bands.iter().flat_map(|b| [b.x0, b.x1]));
        widen(span(xs).unwrap_or((0.0, 1.0)), 0.0)
    });
    let y = p.y_range.unwrap_or_else(|| {
        let ys = p
            .series
            .iter()
            .flat_map(|s| {
                s.points
                    .iter()
                    .filter(|q| q.0 >= x.0 && q.0 <= x.1)
                    .map(|q| q.1)
            })
            .chain(p.hlines.iter().map(|m| m.value));
        widen(span(ys).unwrap_or((0.0, 1.0)), 0.06)
    });
    (x, y)
}

/// The legend corner that covers the fewest data points (the panel's preference wins ties).
fn legend_corner(p: &Panel, (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> SeriesLabelPosition {
    use SeriesLabelPosition::*;
    let corners = [UpperRight, UpperLeft, LowerRight, LowerLeft];
    let labels = p.series.len() + p.bands.len() + p.hlines.len() + p.vlines.len();
    let h = (0.1 * labels as f64 + 0.06).min(0.7);
    let count = |c: &SeriesLabelPosition| -> usize {
        let (left, upper) = match c {
            UpperLeft => (true, true),
            LowerRight => (false, false),
            LowerLeft => (true, false),
            _ => (false, true),
        };
        p.series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|(x, y)| {
                let u = (x - x0) / (x1 - x0);
                let v = (y - y0) / (y1 - y0);
                let in_x = if left { u <= 0.42 } else { u >= 0.58 };
                let in_y = if upper { v >= 1.0 - h } else { v <= h };
                in_x && in_y
            })
            .count()
    };
    let preferred = corners.iter().position(|c| *c == p.legend).unwrap_or(0);
    let mut order: Vec<usize> = (0..4).collect();
    order.sort_by_key(|&i| (count(&corners[i]), usize::from(i != preferred)));
    corners[order[0]].clone()
}

/// A tick label with as many decimals as the axis span needs, and no "-0".
fn tick(v: f64, span: f64) -> String {
    let step = (span.abs() / 8.0).max(1e-12);
    let decimals = (-step.log10().floor()).clamp(0.0, 6.0) as usize;
    let v = if v.abs() < 1e-9 * span.abs().max(1e-300) {
        0.0
    } else {
        v
    };
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// Two path pieces drawn at one legend anchor.
type Swatch<DB> = ComposedElement<(i32, i32), DB, PathElement<(i32, i32)>, PathElement<(i32, i32)>>;

/// A legend swatch `w` pixels wide: a solid line, or two dashes for a dashed series.
fn swatch<DB: DrawingBackend>(
    (x, y): (i32, i32),
    w: i32,
    style: ShapeStyle,
    dashed: bool,
) -> Swatch<DB> {
    let (a, b) = if dashed {
        (w * 9 / 22, w * 14 / 22)
    } else {
        (w / 2, w / 2)
    };
    EmptyElement::at((x, y))
        + PathElement::new(vec![(0, 0), (a, 0)], style)
        + PathElement::new(vec![(b, 0), (w, 0)], style)
}

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

fn draw_panel<DB: DrawingBackend>(
    p: &Panel,
    area: &DrawingArea<DB, Shift>,
    k: u32,
) -> Result<(), String> {
    let z = |v: u32| v * k;
    let zi = |v: i32| v * k as i32;
    let ((x0, x1), (y0, y1)) = ranges(p);
    let mut chart = ChartBuilder::on(area)
        .margin_top(z(8))
        .margin_bottom(z(6))
        .margin_left(z(10))
        .margin_right(z(28))
        .x_label_area_size(z(76))
        .y_label_area_size(z(112))
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .label_style((FAMILY, z(26)).into_font().color(&palette::BLACK))
        .axis_desc_style((FAMILY, z(24)).into_font().color(&palette::BLACK))
        .bold_line_style(RGBColor(218, 218, 218))
        .light_line_style(RGBColor(240, 240, 240))
        .axis_style(RGBColor(90, 90, 90))
        .x_labels(9)
        .y_labels(7)
        .x_label_formatter(&|v| tick(*v, x1 - x0))
        .y_label_formatter(&|v| tick(*v, y1 - y0))
        .draw()
        .map_err(err)?;
    let mut legend = false;
    for b in &p.bands {
        let c = b.color;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(b.x0.max(x0), y0), (b.x1.min(x1), y1)],
                c.mix(0.16).filled(),
            )))
            .map_err(err)?
            .label(b.label.as_str())
            .legend(move |(x, y)| {
                Rectangle::new(
                    [(x, y - zi(7)), (x + zi(22), y + zi(7))],
                    c.mix(0.3).filled(),
                )
            });
        legend = true;
    }
    let pad = 0.01 * (x1 - x0);
    for s in &p.series {
        let visible: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|q| q.0 >= x0 - pad && q.0 <= x1 + pad)
            .collect();
        let pts = thin(&visible);
        let style = ShapeStyle::from(&s.color).stroke_width(z(s.width));
        let drawn = match s.stroke {
            Stroke::Solid => chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(err)?,
            Stroke::Dashed => chart
                .draw_series(DashedLineSeries::new(pts, z(9), z(5), style))
                .map_err(err)?,
        };
        if !s.name.is_empty() {
            let dashed = s.stroke == Stroke::Dashed;
            drawn
                .label(s.name.as_str())
                .legend(move |p| swatch(p, zi(26), style, dashed));
            legend = true;
        }
    }
    for (marks, horizontal) in [(&p.hlines, true), (&p.vlines, false)] {
        for m in marks.iter() {
            let pts = if horizontal {
                vec![(x0, m.value), (x1, m.value)]
            } else {
                vec![(m.value, y0), (m.value, y1)]
            };
            let style = ShapeStyle::from(&m.color).stroke_width(k);
            let drawn = chart
                .draw_series(DashedLineSeries::new(pts, z(7), z(5), style))
                .map_err(err)?;
            if let Some(l) = &m.label {
                let c = m.color;
                drawn
                    .label(l.as_str())
                    .legend(move |p| swatch(p, zi(26), ShapeStyle::from(&c).stroke_width(k), true));
                legend = true;
            }
        }
    }
    if legend {
        chart
            .configure_series_labels()
            .position(legend_corner(p, (x0, x1), (y0, y1)))
            .margin(z(10))
            .legend_area_size(z(42))
            .background_style(WHITE.mix(0.88))
            .border_style(RGBColor(170, 170, 170))
            .label_font((FAMILY, z(20)).into_font().color(&palette::BLACK))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

fn draw_figure<DB: DrawingBackend>(
    fig: &Figure,
    root: &DrawingArea<DB, Shift>,
    k: u32,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(err)?;
    let title = (FAMILY, 28 * k)
        .into_font()
        .style(FontStyle::Bold)
        .color(&palette::BLACK);
    let body = root
        .margin(10 * k, 0, 0, 0)
        .titled(&fig.title, title)
        .map_err(err)?;
    let n = fig.panels.len();
    if n == 0 {
        return Ok(());
    }
    let weights: Vec<u32> = if fig.heights.len() == n {
        fig.heights.iter().map(|h| (*h).max(1)).collect()
    } else {
        vec![1; n]
    };
    let total: u32 = weights.iter().sum();
    let (_, h) = body.dim_in_pixel();
    let mut rest = body;
    for (i, p) in fig.panels.iter().enumerate() {
        if i + 1 == n {
            draw_panel(p, &rest, k)?;
        } else {
            let px = (h as u64 * weights[i] as u64 / total as u64) as i32;
            let (top, bottom) = rest.split_vertically(px);
            draw_panel(p, &top, k)?;
            rest = bottom;
        }
    }
    Ok(())
}

/// The figure as SVG text.
pub(crate) fn render_svg(fig: &Figure) -> Result<String, String> {
    super::font::ensure_registered()?;
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, fig.size).into_drawing_area();
        draw_figure(fig, &root, 1)?;
        root.present().map_err(err)?;
    }
    Ok(s)
}

/// Write the figure as a PNG file `scale` times the figure size (1–4; fonts and lines
/// scale with it), rendered beside `path` and then renamed into place.
pub(crate) fn render_png(fig: &Figure, path: &Path, scale: u32) -> Result<(), String> {
    let k = scale.clamp(1, 4);
    super::font::ensure_registered()?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let tmp = dir.join(format!(".{}.partial.png", fig.name));
    {
        let root = BitMapBackend::new(&tmp, (fig.size.0 * k, fig.size.1 * k)).into_drawing_area();
        draw_figure(fig, &root, k)?;
        root.present().map_err(err)?;
    }
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_ends_and_bounds_count() {
        let pts: Vec<(f64, f64)> = (0..10_001).map(|i| (i as f64, (i as f64).sin())).collect();
        let t = thin(&pts);
        assert!(t.len() <= MAX_POINTS + 1, "{}", t.len());
        assert_eq!(t.first(), pts.first());
        assert_eq!(t.last(), pts.last());
    }

    #[test]
    fn tick_labels() {
        assert_eq!(tick(-1e-17, 1.0), "0.0");
        assert_eq!(tick(0.65, 0.3), "0.65");
        assert_eq!(tick(0.7, 0.3), "0.70");
        assert_eq!(tick(-40.0, 70.0), "-40");
        assert_eq!(tick(-0.004, 1.0), "0.0");
    }

    #[test]
    fn flat_data_gets_a_nonzero_range() {
        let (lo, hi) = widen((2.0, 2.0), 0.05);
        assert!(hi - lo > 0.3, "{lo} {hi}");
        let (lo, hi) = widen((0.0, 0.0), 0.05);
        assert_eq!((lo, hi), (-1.0, 1.0));
    }

    #[test]
    fn svg_has_title_axes_and_curve() {
        let mut p = Panel::new("time t, s", "torque τ, N·m");
        p.series.push(Series::line(
            "hub",
            palette::BLUE,
            (0..100)
                .map(|i| (i as f64 / 100.0, (i as f64 / 10.0).sin()))
                .collect(),
        ));
        p.hlines.push(Mark::new(0.5, Some("limit"), palette::RED));
        let fig = Figure {
            name: "t".into(),
            title: "A test figure".into(),
            caption: String::new(),
            panels: vec![p],
            heights: vec![],
            size: (640, 400),
        };
        let svg = render_svg(&fig).unwrap();
        assert!(
            svg.contains("A test figure") && svg.contains("time t, s") && svg.contains("limit")
        );
        assert!(svg.matches("<polyline").count() >= 2, "{svg}");
    }
}
