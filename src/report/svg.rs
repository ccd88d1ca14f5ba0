//! The SVG renderer (plotters): draws a [`Chart`] and returns its bytes; it computes nothing.
//! Every figure has a title, labelled axes with units and a legend. Text sizes are estimated
//! without font files, so the bytes are the same on every machine.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};

use super::model::{AxisSeries, BandSeries, Chart, Distribution, LegendPlace, MapArrow};

/// The palette (Tableau 10), in series order.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

const SIZE: (u32, u32) = (900, 540);

/// Draws a chart's legend in the one style every figure uses (a macro: plotters' chart types
/// are too generic for a plain function).
macro_rules! draw_legend {
    ($chart:expr, $position:expr, $font_size:expr) => {
        $chart
            .configure_series_labels()
            .position($position)
            .label_font((FONT, $font_size))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(fail("the legend"))?
    };
}

/// A tick label: integers without decimals, others with up to three significant decimals.
fn tick(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 * v.abs().max(1.0) {
        format!("{:.0}", v.round())
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}
const FONT: &str = "sans-serif";

fn fail<E: std::fmt::Display>(what: &str) -> impl FnOnce(E) -> Error + '_ {
    move |e| Error::Failed(format!("drawing {what}: {e}"))
}

fn render(draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<()>) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(fail("the background"))?;
        draw(&root)?;
        root.present().map_err(fail("the figure"))?;
    }
    Ok(svg)
}

/// The SVG text of `chart`.
pub fn svg(chart: &Chart) -> Result<String> {
    match chart {
        Chart::Axis {
            title,
            x_name,
            x_labels,
            y_label,
            series,
            horizon,
        } => axis_chart(title, (x_name, x_labels), y_label, series, *horizon),
        Chart::Bands {
            title,
            x_label,
            y_label,
            series,
            log_y,
            references,
        } => band_chart(title, x_label, y_label, series, *log_y, references),
        Chart::Distribution {
            title,
            y_label,
            horizon,
            cells,
            references,
            censoring,
        } => distribution_chart(title, y_label, *horizon, cells, references, *censoring),
        Chart::Map {
            title,
            rows,
            path,
            arrows,
        } => map_chart(title, rows, path, arrows),
        Chart::HeatMap {
            title,
            x_name,
            x_labels,
            y_name,
            y_labels,
            values,
            value_name,
            undefined_text,
        } => heat_map(
            title,
            (x_name, x_labels),
            (y_name, y_labels),
            values,
            value_name,
            undefined_text,
        ),
        Chart::Lines {
            title,
            x_label,
            y_label,
            series,
            reference_lines,
            legend,
        } => {
            let position = match legend {
                LegendPlace::LowerRight => SeriesLabelPosition::LowerRight,
                LegendPlace::UpperRight => SeriesLabelPosition::UpperRight,
            };
            line_chart(title, (x_label, y_label), series, reference_lines, position)
        }
    }
}

/// The data range of `series` (x and y), with 5% padding on y.
fn bounds(series: &[BandSeries]) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in series {
        for &(x, c, lo, hi) in &s.points {
            x0 = x0.min(x);
            x1 = x1.max(x);
            for v in [c, lo, hi].into_iter().filter(|v| v.is_finite()) {
                y0 = y0.min(v);
                y1 = y1.max(v);
            }
        }
    }
    if !x0.is_finite() || !y0.is_finite() {
        return (0.0, 1.0, 0.0, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    let pad = ((y1 - y0) * 0.05).max(1e-9);
    (x0, x1, y0 - pad, y1 + pad)
}

/// Draws the bands, lines and dashed reference lines of a band chart onto `$chart` (a macro:
/// linear and logarithmic charts have different coordinate types).
macro_rules! draw_bands {
    ($chart:expr, $series:expr, $references:expr, $x0:expr, $x1:expr, $positive:expr) => {
        for (i, s) in $series.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let shown = |v: f64| v.is_finite() && (!$positive || v > 0.0);
            let banded = || s.points.iter().filter(|p| shown(p.2) && shown(p.3));
            let band: Vec<(f64, f64)> = banded()
                .map(|p| (p.0, p.3))
                .chain(banded().rev().map(|p| (p.0, p.2)))
                .collect();
            if band.len() >= 3 {
                $chart
                    .draw_series(std::iter::once(Polygon::new(
                        band,
                        color.mix(0.22).filled(),
                    )))
                    .map_err(fail("a band"))?;
            }
            $chart
                .draw_series(LineSeries::new(
                    s.points.iter().filter(|p| shown(p.1)).map(|p| (p.0, p.1)),
                    color.stroke_width(2),
                ))
                .map_err(fail("a line"))?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
                });
        }
        for (y, label) in $references {
            let (y, label) = (*y, label.as_str());
            let grey = RGBColor(90, 90, 90);
            let drawn = $chart
                .draw_series(DashedLineSeries::new(
                    vec![($x0, y), ($x1, y)],
                    6,
                    4,
                    grey.stroke_width(1),
                ))
                .map_err(fail("a reference line"))?;
            if !label.is_empty() {
                drawn.label(label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], grey.stroke_width(1))
                });
            }
        }
    };
}

/// Whether the data reach the upper right of the plot (the right 45%, top 40%), where the
/// legend would cover them.
fn crowded_upper_right(
    series: &[BandSeries],
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    scale: impl Fn(f64) -> f64,
) -> bool {
    let (xs, ys) = (x0 + 0.55 * (x1 - x0), y0 + 0.6 * (y1 - y0));
    series.iter().any(|s| {
        s.points.iter().any(|p| {
            p.0 >= xs
                && [p.1, p.3]
                    .iter()
                    .any(|v| v.is_finite() && *v > 0.0 && scale(*v) >= ys)
        })
    })
}

/// The legend's corner: upper right unless the data are there.
fn legend_corner(crowded: bool) -> SeriesLabelPosition {
    if crowded {
        SeriesLabelPosition::LowerRight
    } else {
        SeriesLabelPosition::UpperRight
    }
}

/// Lines with bands, e.g. learning curves (paper Fig. 3/4, 6/7), on a linear or a logarithmic
/// y axis, with dashed reference lines (L*, a band).
fn band_chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[BandSeries],
    log_y: bool,
    references: &[(f64, String)],
) -> Result<String> {
    render(|root| {
        let (x0, x1, mut y0, mut y1) = bounds(series);
        for (y, _) in references {
            y0 = y0.min(*y);
            y1 = y1.max(*y);
        }
        let builder = || {
            let mut b = ChartBuilder::on(root);
            b.caption(title, (FONT, 22))
                .margin(16)
                .x_label_area_size(48)
                .y_label_area_size(70);
            b
        };
        if log_y {
            let lo = series
                .iter()
                .flat_map(|s| s.points.iter().flat_map(|p| [p.1, p.2]))
                .chain(references.iter().map(|r| r.0))
                .filter(|v| v.is_finite() && *v > 0.0)
                .fold(f64::INFINITY, f64::min);
            let lo = if lo.is_finite() { lo * 0.8 } else { 1.0 };
            let hi = (y1.max(lo * 10.0)) * 1.25;
            let mut keys = Vec::new();
            let mut decade = 10f64.powf(lo.log10().floor());
            while decade <= hi {
                keys.extend(
                    [1.0, 2.0, 5.0]
                        .map(|k| k * decade)
                        .into_iter()
                        .filter(|v| (lo..=hi).contains(v)),
                );
                decade *= 10.0;
            }
            let mut chart = builder()
                .build_cartesian_2d(x0..x1, (lo..hi).log_scale().with_key_points(keys))
                .map_err(fail("the chart"))?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(format!("{y_label} (log scale)"))
                .label_style((FONT, 14))
                .y_labels(24)
                .x_label_formatter(&|x| tick(*x))
                .y_label_formatter(&|y| tick(*y))
                .draw()
                .map_err(fail("the axes"))?;
            draw_bands!(chart, series, references, x0, x1, true);
            let high = crowded_upper_right(series, x0, x1, lo.ln(), hi.ln(), f64::ln);
            draw_legend!(chart, legend_corner(high), 14);
        } else {
            let mut chart = builder()
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(fail("the chart"))?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(y_label)
                .label_style((FONT, 14))
                .x_label_formatter(&|x| tick(*x))
                .y_labels(12)
                .y_label_formatter(&|y| tick(*y))
                .draw()
                .map_err(fail("the axes"))?;
            draw_bands!(chart, series, references, x0, x1, false);
            let high = crowded_upper_right(series, x0, x1, y0, y1, |y| y);
            draw_legend!(chart, legend_corner(high), 14);
        }
        Ok(())
    })
}

/// Estimates with intervals against an axis's values: one marker and error bar per series and
/// value, series side by side, joined by a thin line; an interval open above (a median that
/// may lie past the budget) reaches the top as a dashed bar, an estimate never reached is an
/// open marker at the horizon. The legend sits in the headroom above the data.
fn axis_chart(
    title: &str,
    (x_name, x_labels): (&str, &[String]),
    y_label: &str,
    series: &[AxisSeries],
    horizon: f64,
) -> Result<String> {
    render(|root| {
        let n = x_labels.len().max(1);
        let finite = series
            .iter()
            .flat_map(|s| s.points.iter().flatten())
            .flat_map(|&(c, lo, hi)| [c, lo, hi])
            .filter(|v| v.is_finite());
        let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in finite {
            y0 = y0.min(v);
            y1 = y1.max(v);
        }
        let open = series
            .iter()
            .flat_map(|s| s.points.iter().flatten())
            .any(|&(c, _, hi)| !c.is_finite() || !hi.is_finite());
        if open || !y1.is_finite() {
            y1 = horizon;
        }
        if !y0.is_finite() {
            y0 = 0.0;
        }
        let span = (y1 - y0).max(1.0);
        let (bottom, top) = ((y0 - 0.08 * span).max(0.0), y1 + 0.3 * span);
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(70)
            .build_cartesian_2d(-0.5..(n as f64 - 0.5), bottom..top)
            .map_err(fail("the chart"))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_desc(x_name)
            .y_desc(y_label)
            .label_style((FONT, 14))
            .x_labels(n)
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 {
                    x_labels.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_label_formatter(&|y| tick(*y))
            .draw()
            .map_err(fail("the axes"))?;
        if open {
            let grey = RGBColor(90, 90, 90);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(-0.5, horizon), (n as f64 - 0.5, horizon)],
                    6,
                    4,
                    grey.stroke_width(1),
                ))
                .map_err(fail("the horizon"))?
                .label(format!("budget ({})", tick(horizon)))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], grey.stroke_width(1))
                });
        }
        let k = series.len().max(1) as f64;
        for (i, s) in series.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let offset = (i as f64 - (k - 1.0) / 2.0) * 0.12;
            let at = |j: usize| j as f64 + offset;
            let line: Vec<(f64, f64)> = s
                .points
                .iter()
                .enumerate()
                .filter_map(|(j, p)| {
                    p.map(|(c, _, _)| (at(j), if c.is_finite() { c } else { horizon }))
                })
                .collect();
            chart
                .draw_series(LineSeries::new(line, color.mix(0.6).stroke_width(1)))
                .map_err(fail("a line"))?;
            for (j, p) in s.points.iter().enumerate() {
                let Some((c, lo, hi)) = *p else { continue };
                let x = at(j);
                let lo = if lo.is_finite() { lo } else { c };
                if hi.is_finite() {
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            vec![(x, lo), (x, hi)],
                            color.stroke_width(2),
                        )))
                        .map_err(fail("an interval"))?;
                    for y in [lo, hi] {
                        chart
                            .draw_series(std::iter::once(PathElement::new(
                                vec![(x - 0.04, y), (x + 0.04, y)],
                                color.stroke_width(2),
                            )))
                            .map_err(fail("an interval"))?;
                    }
                } else if lo.is_finite() {
                    chart
                        .draw_series(DashedLineSeries::new(
                            vec![(x, lo), (x, horizon)],
                            4,
                            3,
                            color.stroke_width(2),
                        ))
                        .map_err(fail("an open interval"))?;
                }
                let style = if c.is_finite() {
                    color.filled()
                } else {
                    color.stroke_width(2)
                };
                let y = if c.is_finite() { c } else { horizon };
                chart
                    .draw_series(std::iter::once(Circle::new((x, y), 5, style)))
                    .map_err(fail("a marker"))?;
            }
            chart
                .draw_series(std::iter::once(Circle::new(
                    (-10.0, -10.0),
                    0,
                    color.filled(),
                )))
                .map_err(fail("the legend"))?
                .label(s.label.clone())
                .legend(move |(x, y)| Circle::new((x + 12, y), 5, color.filled()));
        }
        draw_legend!(chart, SeriesLabelPosition::UpperLeft, 14);
        Ok(())
    })
}

/// Box plots (quartiles, median, 5th–95th percentile whiskers) of the observed values per cell,
/// with the number censored written above each box.
fn distribution_chart(
    title: &str,
    y_label: &str,
    horizon: f64,
    cells: &[Distribution],
    references: &[(f64, String)],
    censoring: bool,
) -> Result<String> {
    use crate::stats::quantile;
    render(|root| {
        let n = cells.len().max(1);
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 22))
            .margin(16)
            .x_label_area_size(60)
            .y_label_area_size(70)
            .build_cartesian_2d((0..n - 1).into_segmented(), 0f64..horizon * 1.1)
            .map_err(fail("the chart"))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_desc("cell (blue: supervised, orange: baseline)")
            .y_desc(y_label)
            .label_style((FONT, if n > 8 { 10 } else { 13 }))
            .y_label_formatter(&|y| tick(*y))
            .x_labels(n)
            .x_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => {
                    cells.get(*i).map_or(String::new(), |c| c.label.clone())
                }
                _ => String::new(),
            })
            .draw()
            .map_err(fail("the axes"))?;
        for (i, c) in cells.iter().enumerate() {
            let color = PALETTE[usize::from(!c.supervised)];
            let total = c.observed.len() as u64 + c.censored;
            let note = if censoring {
                format!("{}/{} cens.", c.censored, total)
            } else {
                String::new()
            };
            chart
                .draw_series(std::iter::once(Text::new(
                    note,
                    (SegmentValue::CenterOf(i), horizon * 1.07),
                    TextStyle::from((FONT, 11).into_font()).pos(
                        plotters::style::text_anchor::Pos::new(
                            plotters::style::text_anchor::HPos::Center,
                            plotters::style::text_anchor::VPos::Center,
                        ),
                    ),
                )))
                .map_err(fail("a note"))?;
            if c.observed.is_empty() {
                continue;
            }
            let q = |p: f64| quantile(&c.observed, p);
            let (w0, q1, med, q3, w1) = (q(0.05), q(0.25), q(0.5), q(0.75), q(0.95));
            let left = SegmentValue::Exact(i);
            let right = SegmentValue::Exact(i + 1);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(left, q1), (right, q3)],
                    color.mix(0.35).filled(),
                )))
                .map_err(fail("a box"))?;
            chart
                .draw_series([
                    PathElement::new(
                        vec![
                            (SegmentValue::Exact(i), med),
                            (SegmentValue::Exact(i + 1), med),
                        ],
                        BLACK.stroke_width(3),
                    ),
                    PathElement::new(
                        vec![
                            (SegmentValue::CenterOf(i), w0),
                            (SegmentValue::CenterOf(i), q1),
                        ],
                        color.stroke_width(2),
                    ),
                    PathElement::new(
                        vec![
                            (SegmentValue::CenterOf(i), q3),
                            (SegmentValue::CenterOf(i), w1),
                        ],
                        color.stroke_width(2),
                    ),
                ])
                .map_err(fail("whiskers"))?;
        }
        for (i, (y, label)) in references.iter().enumerate() {
            let color = PALETTE[(2 + i) % PALETTE.len()];
            chart
                .draw_series(DashedLineSeries::new(
                    vec![
                        (SegmentValue::Exact(0), *y),
                        (SegmentValue::Exact(cells.len()), *y),
                    ],
                    6,
                    4,
                    color.stroke_width(2),
                ))
                .map_err(fail("a reference line"))?
                .label(format!("{label}: {}", tick(*y)))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2))
                });
        }
        // A legend explaining the glyphs.
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(SegmentValue::Exact(0), 0.0), (SegmentValue::Exact(0), 0.0)],
                BLACK.stroke_width(3),
            )))
            .map_err(fail("the legend"))?
            .label(if censoring {
                "median (box: quartiles, whiskers: 5th-95th percentile of the observed values)"
            } else {
                "median (box: quartiles, whiskers: 5th-95th percentile of the runs)"
            })
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLACK.stroke_width(3)));
        // The legend goes where the boxes are not: above them when they stay low (and no
        // censoring notes take the top row).
        let top = cells
            .iter()
            .filter(|c| !c.observed.is_empty())
            .map(|c| quantile(&c.observed, 0.95))
            .chain(references.iter().map(|r| r.0))
            .fold(0.0, f64::max);
        let corner = if !censoring && top < 0.55 * horizon {
            SeriesLabelPosition::UpperRight
        } else {
            SeriesLabelPosition::LowerRight
        };
        draw_legend!(chart, corner, 13);
        Ok(())
    })
}

/// A heat map of `values[y][x]` (NaN = undefined, drawn grey with `undefined_text`).
fn heat_map(
    title: &str,
    (x_name, x_labels): (&str, &[String]),
    (y_name, y_labels): (&str, &[String]),
    values: &[Vec<f64>],
    value_name: &str,
    undefined_text: &str,
) -> Result<String> {
    render(|root| {
        let (nx, ny) = (x_labels.len().max(1), y_labels.len().max(1));
        let finite: Vec<f64> = values
            .iter()
            .flatten()
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let (chart_area, legend_area) = root.split_horizontally(SIZE.0 - 170);
        let mut chart = ChartBuilder::on(&chart_area)
            .caption(title, (FONT, 22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(90)
            .build_cartesian_2d((0..nx - 1).into_segmented(), (0..ny - 1).into_segmented())
            .map_err(fail("the chart"))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(x_name)
            .y_desc(y_name)
            .label_style((FONT, 14))
            .x_labels(nx)
            .y_labels(ny)
            .x_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => x_labels.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .y_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => y_labels.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .draw()
            .map_err(fail("the axes"))?;
        let shade = |v: f64| {
            if !v.is_finite() {
                return RGBColor(200, 200, 200);
            }
            let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
            // Light yellow (low) to dark blue (high).
            let mix = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
            RGBColor(mix(255.0, 8.0), mix(247.0, 48.0), mix(188.0, 107.0))
        };
        for (j, row) in values.iter().enumerate() {
            for (i, &v) in row.iter().enumerate() {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [
                            (SegmentValue::Exact(i), SegmentValue::Exact(j)),
                            (SegmentValue::Exact(i + 1), SegmentValue::Exact(j + 1)),
                        ],
                        shade(v).filled(),
                    )))
                    .map_err(fail("a cell"))?;
                let text = if v.is_finite() {
                    format!("{v}")
                } else {
                    undefined_text.to_string()
                };
                let t = if hi > lo && v.is_finite() {
                    (v - lo) / (hi - lo)
                } else {
                    0.0
                };
                let color = if t > 0.55 { WHITE } else { BLACK };
                chart
                    .draw_series(std::iter::once(Text::new(
                        text,
                        (SegmentValue::CenterOf(i), SegmentValue::CenterOf(j)),
                        (FONT, 16).into_font().color(&color),
                    )))
                    .map_err(fail("a label"))?;
            }
        }
        // Colour scale.
        let legend = legend_area.margin(70, 60, 10, 40);
        let (_, h) = legend.dim_in_pixel();
        for k in 0..h {
            let v = hi - (hi - lo) * f64::from(k) / f64::from(h.max(1));
            legend
                .draw(&Rectangle::new(
                    [(0, k as i32), (24, k as i32 + 1)],
                    shade(v).filled(),
                ))
                .map_err(fail("the scale"))?;
        }
        let label = |s: String, y: i32| legend.draw(&Text::new(s, (30, y), (FONT, 13).into_font()));
        label(format!("{hi}"), 0).map_err(fail("the scale"))?;
        label(format!("{lo}"), h as i32 - 12).map_err(fail("the scale"))?;
        label(value_name.to_string(), h as i32 / 2).map_err(fail("the scale"))?;
        Ok(())
    })
}

/// A plain line chart (no bands): the impulse responses of Fig. 8 and 9.
/// `reference_lines` are dashed horizontal lines; only those with a non-empty label get a legend
/// entry.
fn line_chart(
    title: &str,
    axes: (&str, &str),
    series: &[(String, Vec<(f64, f64)>)],
    reference_lines: &[(f64, String)],
    legend: SeriesLabelPosition,
) -> Result<String> {
    let (x_label, y_label) = axes;
    render(|root| {
        let (mut y0, mut y1, mut x1) = (f64::INFINITY, f64::NEG_INFINITY, 1.0f64);
        for (_, pts) in series {
            for &(x, y) in pts {
                if y.is_finite() {
                    y0 = y0.min(y);
                    y1 = y1.max(y);
                }
                x1 = x1.max(x);
            }
        }
        for &(y, _) in reference_lines {
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if !y0.is_finite() {
            (y0, y1) = (-1.0, 1.0);
        }
        let pad = ((y1 - y0) * 0.06).max(1e-6);
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(70)
            .build_cartesian_2d(0f64..x1, (y0 - pad)..(y1 + pad))
            .map_err(fail("the chart"))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style((FONT, 14))
            .x_label_formatter(&|x| tick(*x))
            .y_label_formatter(&|y| tick(*y))
            .draw()
            .map_err(fail("the axes"))?;
        for (y, label) in reference_lines {
            let (y, label) = (*y, label.as_str());
            let grey = RGBColor(120, 120, 120);
            let drawn = chart
                .draw_series(DashedLineSeries::new(
                    vec![(0.0, y), (x1, y)],
                    6,
                    4,
                    grey.stroke_width(1),
                ))
                .map_err(fail("a reference line"))?;
            if !label.is_empty() {
                drawn.label(label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], grey.stroke_width(1))
                });
            }
        }
        for (i, (label, pts)) in series.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(
                    pts.iter().copied().filter(|p| p.1.is_finite()),
                    color.stroke_width(2),
                ))
                .map_err(fail("a line"))?
                .label(label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
                });
        }
        draw_legend!(chart, legend, 14);
        Ok(())
    })
}

/// The grid map: free cells light, walls dark, S and G labelled, one optimal path as a line
/// through the cell centres, and each waypoint as an arrow in its advised direction.
fn map_chart(
    title: &str,
    rows: &[String],
    path: &[(usize, usize)],
    arrows: &[MapArrow],
) -> Result<String> {
    use crate::env::gridworld::Action;
    let n_rows = rows.len().max(1) as i32;
    let n_cols = rows.iter().map(|r| r.len()).max().unwrap_or(1).max(1) as i32;
    let (width, height) = SIZE;
    let cell = ((width as i32 - 60) / n_cols).min((height as i32 - 90) / n_rows);
    let left = (width as i32 - cell * n_cols) / 2;
    let top = 60;
    let centre = |r: usize, c: usize| {
        (
            left + c as i32 * cell + cell / 2,
            top + r as i32 * cell + cell / 2,
        )
    };
    render(|root| {
        root.draw(&Text::new(
            title.to_string(),
            (left, 20),
            (FONT, 22).into_font(),
        ))
        .map_err(fail("the title"))?;
        for (r, row) in rows.iter().enumerate() {
            for (c, ch) in row.chars().enumerate() {
                let (x, y) = (left + c as i32 * cell, top + r as i32 * cell);
                let fill = if ch == '#' {
                    RGBColor(90, 90, 90)
                } else {
                    RGBColor(250, 246, 220)
                };
                root.draw(&Rectangle::new(
                    [(x, y), (x + cell, y + cell)],
                    fill.filled(),
                ))
                .map_err(fail("a cell"))?;
                root.draw(&Rectangle::new(
                    [(x, y), (x + cell, y + cell)],
                    RGBColor(200, 200, 200).stroke_width(1),
                ))
                .map_err(fail("a cell border"))?;
                if ch == 'S' || ch == 'G' {
                    let (cx, cy) = centre(r, c);
                    root.draw(&Text::new(
                        ch.to_string(),
                        (cx - cell / 6, cy - cell / 4),
                        (FONT, cell / 2).into_font().color(&BLACK),
                    ))
                    .map_err(fail("a label"))?;
                }
            }
        }
        let small = (FONT, 12).into_font();
        for r in 0..n_rows {
            root.draw(&Text::new(
                r.to_string(),
                (left - 18, top + r * cell + cell / 2 - 6),
                small.clone(),
            ))
            .map_err(fail("a row label"))?;
        }
        for c in 0..n_cols {
            root.draw(&Text::new(
                c.to_string(),
                (left + c * cell + cell / 2 - 4, top - 16),
                small.clone(),
            ))
            .map_err(fail("a column label"))?;
        }
        let line: Vec<(i32, i32)> = path.iter().map(|&(r, c)| centre(r, c)).collect();
        root.draw(&PathElement::new(line, PALETTE[0].stroke_width(4)))
            .map_err(fail("the path"))?;
        for a in arrows {
            let (cx, cy) = centre(a.row, a.col);
            let (dx, dy) = match a.action {
                Action::Up => (0, -1),
                Action::Down => (0, 1),
                Action::Right => (1, 0),
                Action::Left => (-1, 0),
            };
            let len = cell * 2 / 5;
            let tip = (cx + dx * len, cy + dy * len);
            let tail = (cx - dx * len, cy - dy * len);
            let red = PALETTE[3];
            root.draw(&PathElement::new(vec![tail, tip], red.stroke_width(4)))
                .map_err(fail("an arrow"))?;
            let head = cell / 6;
            let (px, py) = (-dy, dx);
            root.draw(&Polygon::new(
                vec![
                    (tip.0 + dx * head, tip.1 + dy * head),
                    (tip.0 + px * head, tip.1 + py * head),
                    (tip.0 - px * head, tip.1 - py * head),
                ],
                red.filled(),
            ))
            .map_err(fail("an arrowhead"))?;
        }
        let legend_y = top + n_rows * cell + 8;
        root.draw(&Text::new(
            "blue: one optimal path; red arrows: waypoints and their advised action; grey: walls",
            (left, legend_y),
            (FONT, 14).into_font(),
        ))
        .map_err(fail("the legend"))?;
        Ok(())
    })
}
