//! The report's figures, in report order: across each swept axis (medians, Kaplan–Meier and
//! learning curves overlaid), per cell when asked, the distributions, the heat map, and the
//! world's own ([`crate::world::ReportParts`]). Each is chart data ([`crate::chart`]); the SVG
//! renderer draws it.

use crate::chart::{AxisSeries, BandSeries, Chart, Distribution, Figure, Placement};
use crate::named::Named;
use crate::spec::Axis;
use crate::sweep::{Cell, Experiment};
use crate::world::{DistributionFigure, LateFigure, ReportParts};

use super::analysis::Analysis;
use super::data::CurveRow;
use super::model::{ReportModel, ReportOptions};
use super::text::fmt;

/// The headline metric: its Kaplan–Meier curves and medians are what the figures across an
/// axis and the heat map show.
pub const HEADLINE: &str = "e_conv";

/// Turns a Kaplan–Meier curve (time, S, lower, upper) into the step function of
/// "fraction with the event by t" = 1 − S and its band, from 0 to `horizon`.
pub fn km_steps(curve: &[(f64, f64, f64, f64)], horizon: f64) -> Vec<(f64, f64, f64, f64)> {
    let mut points = vec![(0.0, 0.0, 0.0, 0.0)];
    let mut last = (0.0, 0.0, 0.0);
    for &(t, s, lo, hi) in curve {
        if t > horizon {
            break;
        }
        points.push((t, last.0, last.1, last.2));
        last = (1.0 - s, 1.0 - hi, 1.0 - lo);
        points.push((t, last.0, last.1, last.2));
    }
    points.push((horizon, last.0, last.1, last.2));
    points
}

fn curve_series(curves: &[CurveRow], cell: &Cell, name: &str, label: String) -> BandSeries {
    BandSeries {
        label,
        points: curves
            .iter()
            .filter(|c| c.cell_id == cell.id && c.is(name))
            .map(|c| (f64::from(c.episode_last), c.mean, c.mean_lo, c.mean_hi))
            .collect(),
    }
}

pub(super) fn figures(
    experiment: &Experiment,
    model: &ReportModel,
    curves: &[CurveRow],
    parts: &ReportParts,
    options: &ReportOptions,
) -> Vec<Figure> {
    let cells = &model.cells;
    let analysis = &model.analysis;
    let pct = model.percent();
    let mut figures = axis_figures(experiment, model, curves);
    let across_axes = !figures.is_empty();
    figures.extend(parts.early_figures.iter().cloned());
    let headline = analysis.metrics[analysis.metric_index_named(HEADLINE)];
    let pairs: Vec<(usize, usize)> = analysis
        .comparisons
        .iter()
        .filter(|c| c.metric == headline)
        .map(|c| (c.cell_id, c.baseline_id))
        .collect();
    // Per-cell figures when asked for, or when no axis has two supervised values to overlay.
    let per_cell = options.per_cell_figures || !across_axes;
    for &(sup, base) in pairs.iter().filter(|_| per_cell) {
        let pair = [&cells[sup], &cells[base]];
        for curve in 0..experiment.curve_metrics().len() {
            figures.push(learning_curve_figure(
                experiment,
                model,
                curves,
                curve,
                &pair,
                format!("Learning curve, {} vs baseline", cells[sup].short()),
                format!(
                    "learning_curve_{}_cell{sup:03}.svg",
                    experiment.curve_metrics()[curve].name
                ),
            ));
        }
        for m in analysis.with_figures() {
            figures.push(km_figure(
                model,
                m,
                &pair,
                format!("{} vs baseline", cells[sup].short()),
                format!("km_{}_cell{sup:03}.svg", analysis.metrics[m].name()),
                &pct,
            ));
        }
    }
    let labels = varying_labels(cells);
    let distribution =
        |m: usize, title: String, references: Vec<(f64, String)>| Chart::Distribution {
            title,
            y_label: analysis.metrics[m].unit().into(),
            horizon: analysis.horizons[m],
            cells: metric_distributions(model, m, &labels),
            references,
            censoring: true,
        };
    for m in analysis.with_figures() {
        let metric = analysis.metrics[m];
        let title = format!(
            "Distribution of {} per cell (converged runs)",
            metric.name()
        );
        figures.push(Figure {
            file: format!("distribution_{}.svg", metric.name()),
            placement: Placement::Figures,
            caption: title.clone(),
            chart: distribution(m, title, Vec::new()),
        });
    }
    figures.extend(heat_map(experiment, analysis));
    for late in &parts.late_figures {
        match late {
            LateFigure::Drawn(figure) => figures.push(figure.clone()),
            LateFigure::Distribution(d) => figures.extend(distribution_figure(model, d, &labels)),
        }
    }
    figures
}

/// Each cell's observed values of time-to-event metric `m` and its censored count.
fn metric_distributions(model: &ReportModel, m: usize, labels: &[String]) -> Vec<Distribution> {
    model
        .cells
        .iter()
        .map(|c| {
            let s = &model.analysis.summaries[c.id][m];
            Distribution {
                label: labels[c.id].clone(),
                observed: s.observed_values.clone(),
                censored: s.n - s.n_observed,
                supervised: !c.is_baseline(),
            }
        })
        .collect()
}

/// A world's distribution figure of one of its metrics or measures, from the report's numbers.
fn distribution_figure(
    model: &ReportModel,
    d: &DistributionFigure,
    labels: &[String],
) -> Option<Figure> {
    let analysis = &model.analysis;
    let (cells, horizon, unit, censoring) =
        if let Some(m) = analysis.metrics.iter().position(|m| m.name() == d.metric) {
            (
                metric_distributions(model, m, labels),
                analysis.horizons[m],
                analysis.metrics[m].unit(),
                true,
            )
        } else {
            let m = analysis
                .measures
                .iter()
                .position(|m| m.name() == d.metric)?;
            let cells = model
                .cells
                .iter()
                .map(|c| Distribution {
                    label: labels[c.id].clone(),
                    observed: analysis.value_summaries[c.id][m].values.clone(),
                    censored: 0,
                    supervised: !c.is_baseline(),
                })
                .collect();
            (cells, f64::NAN, "", false)
        };
    Some(Figure {
        file: d.file.clone(),
        placement: Placement::Figures,
        caption: d.caption.clone(),
        chart: Chart::Distribution {
            title: d.title.clone(),
            y_label: d.y_label.clone().unwrap_or_else(|| unit.into()),
            horizon: d.horizon.unwrap_or(horizon),
            cells,
            references: d.references.clone(),
            censoring,
        },
    })
}

/// A cell's value on `axis` as the spec spells it (`none`, `default`, `all` for absent values).
pub fn axis_text(cell: &Cell, axis: Axis) -> String {
    match axis {
        Axis::Waypoints => cell.waypoints.clone().unwrap_or_else(|| "none".into()),
        Axis::Boxes => cell
            .boxes
            .map_or_else(|| "default".into(), |b| b.name().to_string()),
        Axis::AdviceEpisodes => cell
            .advice_episodes
            .map_or_else(|| "all".into(), |k| k.to_string()),
        numeric => cell.number(numeric).to_string(),
    }
}

fn axis_symbol(axis: Axis) -> &'static str {
    match axis {
        Axis::Epsilon => "ε",
        Axis::Alpha => "α",
        Axis::Gamma => "γ",
        Axis::SupervisorFraction => "f",
        Axis::AdviceEpisodes => "K",
        Axis::Waypoints => "waypoints",
        Axis::Boxes => "boxes",
    }
}

/// Each cell's label by the parameters that vary across the sweep ("ε=0.1 f=1 paper"), so
/// that a figure's cells read without the table of cells.
fn varying_labels(cells: &[Cell]) -> Vec<String> {
    let varying: Vec<Axis> = Axis::ALL
        .iter()
        .copied()
        .filter(|&a| {
            let first = cells.first().map(|c| axis_text(c, a));
            cells.iter().any(|c| Some(axis_text(c, a)) != first)
        })
        .collect();
    cells
        .iter()
        .map(|c| {
            let parts: Vec<String> = varying
                .iter()
                .filter(|&&a| {
                    !(c.is_baseline() && matches!(a, Axis::Waypoints | Axis::AdviceEpisodes))
                })
                .map(|&a| match a {
                    Axis::Waypoints | Axis::Boxes => axis_text(c, a),
                    _ => format!("{}={}", axis_symbol(a), axis_text(c, a)),
                })
                .collect();
            if parts.is_empty() {
                format!("cell {}", c.id)
            } else {
                parts.join(" ")
            }
        })
        .collect()
}

/// The supervised cells along one swept axis, the others held at one combination of values.
struct AxisGroup<'a> {
    axis: Axis,
    /// The other parameters, as "ε=0.1 f=1", for titles.
    held: String,
    /// (axis value, supervised cell), in the spec's order of the axis's values.
    cells: Vec<(String, &'a Cell)>,
}

fn axis_groups(experiment: &Experiment) -> Vec<AxisGroup<'_>> {
    let mut groups = Vec::new();
    for (axis, values) in experiment.spec().axes.iter() {
        let order = values.texts();
        if order.len() < 2 {
            continue;
        }
        let mut keyed: Vec<(String, Vec<(String, &Cell)>)> = Vec::new();
        for c in experiment.cells().iter().filter(|c| !c.is_baseline()) {
            let held: Vec<String> = Axis::ALL
                .iter()
                .copied()
                .filter(|&a| {
                    a != axis
                        && experiment
                            .spec()
                            .axes
                            .iter()
                            .any(|(b, v)| b == a && v.len() > 1)
                })
                .map(|a| format!("{}={}", axis_symbol(a), axis_text(c, a)))
                .collect();
            let key = held.join(" ");
            match keyed.iter_mut().find(|(k, _)| *k == key) {
                Some((_, v)) => v.push((axis_text(c, axis), c)),
                None => keyed.push((key, vec![(axis_text(c, axis), c)])),
            }
        }
        for (held, mut members) in keyed {
            members.sort_by_key(|(v, _)| order.iter().position(|o| o == v).unwrap_or(usize::MAX));
            if members.len() >= 2 {
                groups.push(AxisGroup {
                    axis,
                    held,
                    cells: members,
                });
            }
        }
    }
    groups
}

/// The headline figures: for each swept axis (the others held at each of their values), the
/// median of each time-to-event metric against the axis's values, supervised and baseline as
/// two series; and the Kaplan–Meier and learning curves of every value of the axis overlaid.
fn axis_figures(experiment: &Experiment, model: &ReportModel, curves: &[CurveRow]) -> Vec<Figure> {
    let analysis = &model.analysis;
    let pct = model.percent();
    let baseline_of = |cell: usize| {
        analysis
            .comparisons
            .iter()
            .find(|c| c.cell_id == cell)
            .map(|c| c.baseline_id)
    };
    let groups = axis_groups(experiment);
    let mut figures = Vec::new();
    for (g, group) in groups.iter().enumerate() {
        let axis = group.axis;
        let suffix = if groups.iter().filter(|h| h.axis == axis).count() > 1 {
            format!("_{g:02}")
        } else {
            String::new()
        };
        let held = if group.held.is_empty() {
            String::new()
        } else {
            format!(" ({})", group.held)
        };
        let x_labels: Vec<String> = group.cells.iter().map(|(v, _)| v.clone()).collect();
        for m in analysis.with_figures() {
            let metric = analysis.metrics[m];
            let point = |cell: Option<usize>| {
                cell.map(|c| {
                    let i = &analysis.summaries[c][m].km_median;
                    (i.value, i.lo, i.hi)
                })
            };
            let series = vec![
                AxisSeries {
                    label: "supervised".into(),
                    points: group.cells.iter().map(|(_, c)| point(Some(c.id))).collect(),
                },
                AxisSeries {
                    label: "baseline (f = 0, its pair)".into(),
                    points: group
                        .cells
                        .iter()
                        .map(|(_, c)| point(baseline_of(c.id)))
                        .collect(),
                },
            ];
            let title = format!("Median {} by {}{held}", metric.name(), axis_symbol(axis));
            figures.push(Figure {
                file: format!("by_{}_{}{suffix}.svg", axis.name(), metric.name()),
                placement: Placement::Findings,
                caption: format!(
                    "{title}: Kaplan–Meier median with its {pct}% interval (Brookmeyer–Crowley), supervised against its baseline; a bar reaching the top is an interval open above (the median may lie past the budget); greedy policy"
                ),
                chart: Chart::Axis {
                    title,
                    x_name: axis.name().into(),
                    x_labels: x_labels.clone(),
                    y_label: format!("{} ({})", metric.name(), metric.unit()),
                    series,
                    horizon: analysis.horizons[m],
                },
            });
        }
        let members: Vec<&Cell> = group.cells.iter().map(|(_, c)| *c).collect();
        let mut overlaid = members.clone();
        let baselines: Vec<usize> = members.iter().filter_map(|c| baseline_of(c.id)).collect();
        let shared = baselines
            .first()
            .filter(|&&b| baselines.iter().all(|&x| x == b));
        if let Some(&b) = shared {
            overlaid.push(&model.cells[b]);
        }
        let m = analysis.metric_index_named(HEADLINE);
        figures.push(km_figure(
            model,
            m,
            &overlaid,
            format!("every {}{held}", axis_symbol(axis)),
            format!(
                "km_{}_by_{}{suffix}.svg",
                analysis.metrics[m].name(),
                axis.name()
            ),
            &pct,
        ));
        for (curve, info) in experiment.curve_metrics().iter().enumerate() {
            figures.push(learning_curve_figure(
                experiment,
                model,
                curves,
                curve,
                &overlaid,
                format!("Learning curves by {}{held}", axis_symbol(axis)),
                format!(
                    "learning_curve_{}_by_{}{suffix}.svg",
                    info.name,
                    axis.name()
                ),
            ));
        }
    }
    figures
}

/// A series's legend label: "supervised: …" or "baseline: …" and the cell's parameters.
fn arm_label(cell: &Cell) -> String {
    format!(
        "{}: {}",
        if cell.is_baseline() {
            "baseline"
        } else {
            "supervised"
        },
        cell.short()
    )
}

/// The last episode worth showing for `cells`: a little past the largest value observed of
/// the headline metric, at most the budget.
fn x_clip(model: &ReportModel, m: usize, cells: &[&Cell]) -> f64 {
    let horizon = model.analysis.horizons[m];
    let last = cells
        .iter()
        .filter_map(|c| {
            model.analysis.summaries[c.id][m]
                .observed_values
                .last()
                .copied()
        })
        .fold(0.0_f64, f64::max);
    let censored = cells.iter().any(|c| {
        let s = &model.analysis.summaries[c.id][m];
        s.n_observed < s.n
    });
    if last <= 0.0 || censored {
        return horizon;
    }
    (last * 1.15).ceil().min(horizon)
}

fn learning_curve_figure(
    experiment: &Experiment,
    model: &ReportModel,
    curves: &[CurveRow],
    curve: usize,
    cells: &[&Cell],
    title: String,
    file: String,
) -> Figure {
    let info = experiment.curve_metrics()[curve];
    // curves.csv holds 95% t-intervals whatever the report's confidence level.
    let y_label = format!("{} (mean, 95% band)", info.label);
    let clip = if info.clip {
        x_clip(model, model.analysis.metric_index_named(HEADLINE), cells)
    } else {
        f64::INFINITY
    };
    let series = cells
        .iter()
        .map(|c| {
            let mut s = curve_series(curves, c, info.name, arm_label(c));
            s.points.retain(|p| p.0 <= clip);
            s
        })
        .collect();
    Figure {
        file,
        placement: Placement::Figures,
        caption: format!("{title}: {y_label}; {}", info.policy),
        chart: Chart::Bands {
            title,
            x_label: "episode".into(),
            y_label,
            series,
            log_y: info.log_y,
            references: experiment.world().curve_references(curve),
        },
    }
}

fn km_figure(
    model: &ReportModel,
    m: usize,
    cells: &[&Cell],
    what: String,
    file: String,
    pct: &str,
) -> Figure {
    let analysis = &model.analysis;
    let clip = x_clip(model, m, cells);
    let series = cells
        .iter()
        .map(|c| {
            let mut points = km_steps(&analysis.summaries[c.id][m].curve, analysis.horizons[m]);
            if let Some(last) = points.iter().rev().find(|p| p.0 <= clip).copied() {
                points.retain(|p| p.0 <= clip);
                points.push((clip, last.1, last.2, last.3));
            }
            BandSeries {
                label: arm_label(c),
                points,
            }
        })
        .collect();
    let title = format!(
        "Fraction with {} by episode (Kaplan–Meier, {pct}% log-log band)",
        analysis.metrics[m].name()
    );
    Figure {
        file,
        placement: Placement::Figures,
        caption: format!("{title}: {what}"),
        chart: Chart::Bands {
            title,
            x_label: "episode".into(),
            y_label: "fraction of runs".into(),
            series,
            log_y: false,
            references: Vec::new(),
        },
    }
}

fn heat_map(experiment: &Experiment, analysis: &Analysis) -> Option<Figure> {
    let axes: Vec<(Axis, Vec<String>)> = experiment
        .spec()
        .axes
        .iter()
        .filter(|(_, v)| v.len() > 1)
        .map(|(a, v)| (a, v.texts()))
        .collect();
    let [(x_axis, x_values), (y_axis, y_values)] = axes.as_slice() else {
        return None;
    };
    // A baseline has no waypoints: it stands for every set at f = 0.
    let matches = |c: &Cell, axis: Axis, v: &String| {
        (axis == Axis::Waypoints && c.is_baseline()) || axis_text(c, axis) == *v
    };
    let headline = analysis.metric_index_named(HEADLINE);
    let values: Vec<Vec<f64>> = y_values
        .iter()
        .map(|y| {
            x_values
                .iter()
                .map(|x| {
                    experiment
                        .cells()
                        .iter()
                        .find(|c| matches(c, *x_axis, x) && matches(c, *y_axis, y))
                        .map_or(f64::NAN, |c| {
                            analysis.summaries[c.id][headline].km_median.value
                        })
                })
                .collect()
        })
        .collect();
    // A map of nothing but "not reached" says less than the table does.
    if !values.iter().flatten().any(|v| v.is_finite()) {
        return None;
    }
    let title = format!(
        "Median episodes to convergence over {} × {}",
        x_axis.name(),
        y_axis.name()
    );
    Some(Figure {
        file: "heatmap_e_conv.svg".into(),
        placement: Placement::Figures,
        caption: title.clone(),
        chart: Chart::HeatMap {
            title,
            x_name: x_axis.name().into(),
            x_labels: x_values.clone(),
            y_name: y_axis.name().into(),
            y_labels: y_values.clone(),
            values,
            value_name: "median E_conv".into(),
            undefined_text: format!("> {}", fmt(analysis.horizons[headline], 0)),
        },
    })
}
