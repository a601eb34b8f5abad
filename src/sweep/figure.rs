//! The sweep's figure: t_f / rigid-arm bound of each line over the workspace (the report's
//! font and palette), `sweep_map.png`.

use crate::report::font::{ensure_registered, FAMILY};
use crate::report::plot::palette;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// Colour of `u` ∈ [0, 1] on a blue → green → yellow → vermillion scale.
fn colour(u: f64) -> RGBColor {
    let stops = [
        palette::BLUE,
        palette::SKY,
        palette::GREEN,
        RGBColor(240, 228, 66),
        palette::RED,
    ];
    let u = if u.is_finite() {
        u.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = u * (stops.len() - 1) as f64;
    let i = (x.floor() as usize).min(stops.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (stops[i], stops[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// A line of the sweep: its mean ratio over the cases that reached a usable trajectory
/// (None: every case on it failed or was infeasible).
struct Line {
    start: (f64, f64),
    end: (f64, f64),
    ratio: Option<f64>,
}

fn lines(header: &[String], rows: &BTreeMap<usize, Vec<String>>) -> Result<Vec<Line>, String> {
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| format!("results.csv has no column {name}"))
    };
    let (sx, sy, ex, ey) = (
        col("start_x")?,
        col("start_y")?,
        col("end_x")?,
        col("end_y")?,
    );
    let (status, ratio) = (col("status")?, col("t_f_over_rigid")?);
    let mut by_line: BTreeMap<String, (Line, f64, usize)> = BTreeMap::new();
    for cells in rows.values() {
        let f = |j: usize| {
            cells
                .get(j)
                .and_then(|c| c.parse::<f64>().ok())
                .unwrap_or(f64::NAN)
        };
        let key = format!("{} {} {} {}", cells[sx], cells[sy], cells[ex], cells[ey]);
        let entry = by_line.entry(key).or_insert_with(|| {
            (
                Line {
                    start: (f(sx), f(sy)),
                    end: (f(ex), f(ey)),
                    ratio: None,
                },
                0.0,
                0,
            )
        });
        let usable = matches!(cells[status].as_str(), "converged" | "feasible");
        if usable && f(ratio).is_finite() {
            entry.1 += f(ratio);
            entry.2 += 1;
        }
    }
    Ok(by_line
        .into_values()
        .map(|(mut l, sum, n)| {
            l.ratio = (n > 0).then(|| sum / n as f64);
            l
        })
        .collect())
}

/// Draw the map of `rows` (columns `header`) into `png`; `reach` (inner, outer radius, m)
/// draws the workspace's bounds.
pub fn write_map(
    header: &[String],
    rows: &BTreeMap<usize, Vec<String>>,
    reach: Option<(f64, f64)>,
    png: &Path,
) -> Result<(), String> {
    ensure_registered()?;
    let lines = lines(header, rows)?;
    let ratios: Vec<f64> = lines.iter().filter_map(|l| l.ratio).collect();
    let (lo, hi) = match ratios
        .iter()
        .copied()
        .fold(None, |m: Option<(f64, f64)>, r| {
            Some(m.map_or((r, r), |(a, b)| (a.min(r), b.max(r))))
        }) {
        Some((a, b)) if b - a > 1e-9 => (a, b),
        Some((a, _)) => (a - 0.01, a + 0.01),
        None => (1.0, 1.1),
    };
    let mut pts: Vec<(f64, f64)> = lines.iter().flat_map(|l| [l.start, l.end]).collect();
    pts.retain(|p| p.0.is_finite() && p.1.is_finite());
    if let Some((_, outer)) = reach {
        pts.extend([(0.0, 0.0), (outer, 0.0)]);
    }
    let span = |f: fn(&(f64, f64)) -> f64| {
        let (a, b) = pts
            .iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if a.is_finite() {
            (a, b)
        } else {
            (-1.0, 1.0)
        }
    };
    let ((x0, x1), (y0, y1)) = (span(|p| p.0), span(|p| p.1));
    // Equal scales: the larger span sets both, centred on the data.
    let half = 0.55 * (x1 - x0).max(y1 - y0).max(0.1);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (xr, yr) = ((cx - half)..(cx + half), (cy - half)..(cy + half));

    let dir = png.parent().unwrap_or(Path::new("."));
    let tmp = dir.join(".sweep_map.partial.png");
    {
        let root = BitMapBackend::new(&tmp, (1100, 900)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let title = (FAMILY, 28)
            .into_font()
            .style(FontStyle::Bold)
            .color(&palette::BLACK);
        let body = root
            .margin(10, 10, 10, 10)
            .titled("t_f / rigid-arm bound over the workspace", title)
            .map_err(err)?;
        let (map, bar) = body.split_horizontally(930);
        let mut chart = ChartBuilder::on(&map)
            .margin(10)
            .x_label_area_size(55)
            .y_label_area_size(70)
            .build_cartesian_2d(xr.clone(), yr.clone())
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .label_style((FAMILY, 20).into_font().color(&palette::BLACK))
            .axis_desc_style((FAMILY, 22).into_font().color(&palette::BLACK))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        if let Some((inner, outer)) = reach {
            for r in [inner, outer] {
                // Only the arcs inside the axes (a clipped arc would run along the frame).
                let mut arc = Vec::new();
                for k in 0..=720 {
                    let a = (k as f64 * 0.5).to_radians();
                    let p = (r * a.cos(), r * a.sin());
                    let inside = xr.contains(&p.0) && yr.contains(&p.1);
                    if inside {
                        arc.push(p);
                    }
                    if !inside || k == 720 {
                        let pts = std::mem::take(&mut arc);
                        if pts.len() > 1 {
                            chart
                                .draw_series(LineSeries::new(pts, palette::GRAY.stroke_width(1)))
                                .map_err(err)?;
                        }
                    }
                }
            }
            chart
                .draw_series(std::iter::once(Cross::new(
                    (0.0, 0.0),
                    8,
                    palette::BLACK.stroke_width(2),
                )))
                .map_err(err)?;
        }
        for l in &lines {
            let (c, w) = match l.ratio {
                Some(r) => (colour((r - lo) / (hi - lo)), 4),
                None => (palette::GRAY, 1),
            };
            chart
                .draw_series(LineSeries::new([l.start, l.end], c.stroke_width(w)))
                .map_err(err)?;
            let marker: Box<dyn Fn((f64, f64)) -> _> = Box::new(|p| Circle::new(p, 5, c.filled()));
            chart
                .draw_series(std::iter::once(marker(l.start)))
                .map_err(err)?;
            if l.ratio.is_none() {
                chart
                    .draw_series(std::iter::once(Cross::new(
                        l.start,
                        7,
                        palette::RED.stroke_width(2),
                    )))
                    .map_err(err)?;
            }
        }
        let mut scale = ChartBuilder::on(&bar)
            .margin_top(40)
            .margin_bottom(70)
            .margin_left(10)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..1.0, lo..hi)
            .map_err(err)?;
        scale
            .configure_mesh()
            .disable_x_mesh()
            .disable_x_axis()
            .y_desc("t_f / rigid bound")
            .label_style((FAMILY, 18).into_font().color(&palette::BLACK))
            .axis_desc_style((FAMILY, 20).into_font().color(&palette::BLACK))
            .draw()
            .map_err(err)?;
        let n = 100;
        scale
            .draw_series((0..n).map(|k| {
                let (a, b) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
                Rectangle::new(
                    [(0.0, lo + (hi - lo) * a), (1.0, lo + (hi - lo) * b)],
                    colour(0.5 * (a + b)).filled(),
                )
            }))
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    std::fs::rename(&tmp, png).map_err(|e| format!("cannot write {}: {e}", png.display()))
}
