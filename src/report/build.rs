//! `srl-sweep report DIR`: recomputes every report file from `spec.toml`, `runs.csv` and
//! `curves.csv` (so merged shards and old sweeps get reports too).

use std::path::Path;

use crate::control::lq::{LqController, LqVariant, design};
use crate::control::run_recovery;
use crate::error::{Error, Result};
use crate::spec::Task;
use crate::stats::bootstrap::BootstrapConfig;
use crate::sweep::runner::{recorded_experiment, spec_hash};
use crate::sweep::{Cell, Experiment};

use super::analysis::{Analysis, analyse};
use super::data::{CurveRow, RunRow, read_curves, read_runs};
use super::figures::{
    BandSeries, Distribution, band_chart, distribution_chart, heat_map, km_steps, line_chart,
};
use super::markdown::{Context, fmt, report_md};
use super::render::{comparisons_csv, report_json, summary_csv};
use super::write_atomic;
use plotters::prelude::SeriesLabelPosition;

/// Writes summary.csv, comparisons.csv, report.json, report.md and figures/ into `dir`.
pub fn write_report(dir: &Path) -> Result<()> {
    let experiment = recorded_experiment(dir)?;
    let spec = experiment.spec();
    let rows = read_runs(&dir.join("runs.csv"))?;
    let curves = read_curves(&dir.join("curves.csv"))?;
    let cells = experiment.cells();
    if rows.len() as u64 != experiment.n_runs() {
        return Err(Error::Input(format!(
            "{}: has {} runs, the spec has {}; run or merge the sweep first",
            dir.join("runs.csv").display(),
            rows.len(),
            experiment.n_runs()
        )));
    }
    if let Some(bad) = rows.iter().find(|r| r.cell_id >= cells.len()) {
        return Err(Error::Input(format!(
            "{}: run {} names cell {}, the spec has {}",
            dir.join("runs.csv").display(),
            bad.run_id,
            bad.cell_id,
            cells.len()
        )));
    }
    let cfg = BootstrapConfig {
        resamples: spec.report.bootstrap_resamples,
        confidence: spec.report.confidence,
        seed: spec.report.bootstrap_seed,
    };
    let analysis = analyse(
        spec.task,
        spec.episodes,
        cells,
        &rows,
        &cfg,
        spec.report.aa_splits,
    );
    let hash = spec_hash(spec);
    let figures_dir = dir.join("figures");
    std::fs::create_dir_all(&figures_dir)
        .map_err(|e| Error::io(format!("creating {}", figures_dir.display()), e))?;
    let mut ctx = Context {
        spec_hash: hash.clone(),
        runs: rows.len(),
        env_steps: rows.iter().map(|r| r.total_steps).sum(),
        ..Context::default()
    };
    draw_figures(
        &figures_dir,
        &experiment,
        &analysis,
        &curves,
        &rows,
        &mut ctx,
    )?;
    write_atomic(&dir.join("summary.csv"), &summary_csv(cells, &analysis)?)?;
    write_atomic(
        &dir.join("comparisons.csv"),
        &comparisons_csv(cells, &analysis)?,
    )?;
    let mut json =
        serde_json::to_string_pretty(&report_json(spec, &hash, cells, &analysis, rows.len()))
            .expect("serialisable");
    json.push('\n');
    write_atomic(&dir.join("report.json"), json.as_bytes())?;
    write_atomic(
        &dir.join("report.md"),
        report_md(spec, cells, &analysis, &ctx).as_bytes(),
    )?;
    Ok(())
}

fn short(cell: &Cell) -> String {
    match &cell.waypoints {
        Some(w) => format!("ε={} f={} {w}", cell.epsilon, cell.supervisor_fraction),
        None => format!("ε={} f={}", cell.epsilon, cell.supervisor_fraction),
    }
}

fn curve_series(curves: &[CurveRow], cell: &Cell, metric: &str, label: String) -> BandSeries {
    BandSeries {
        label,
        points: curves
            .iter()
            .filter(|c| c.cell_id == cell.id && c.metric == metric)
            .map(|c| (f64::from(c.episode_last), c.mean, c.mean_lo, c.mean_hi))
            .collect(),
    }
}

fn draw_figures(
    dir: &Path,
    experiment: &Experiment,
    analysis: &Analysis,
    curves: &[CurveRow],
    rows: &[RunRow],
    ctx: &mut Context,
) -> Result<()> {
    let spec = experiment.spec();
    let cells = experiment.cells();
    let grid = spec.task == Task::Gridworld;
    let pairs: Vec<(usize, usize)> = analysis
        .comparisons
        .iter()
        .filter(|c| c.metric.name == "e_conv")
        .map(|c| (c.cell_id, c.baseline_id))
        .collect();
    let curve_metrics: &[(&str, &str)] = if grid {
        &[("steps", "steps per episode (mean, 95% band)")]
    } else {
        &[
            (
                "steps_upright",
                "steps in U (|θ| ≤ 15°) per episode (mean, 95% band)",
            ),
            (
                "longest_upright",
                "longest run in U per episode, steps (mean, 95% band)",
            ),
        ]
    };
    for &(sup, base) in &pairs {
        for &(metric, y_label) in curve_metrics {
            let file = format!("learning_curve_{metric}_cell{sup}.svg");
            let series = [
                curve_series(
                    curves,
                    &cells[sup],
                    metric,
                    format!("supervised: {}", short(&cells[sup])),
                ),
                curve_series(
                    curves,
                    &cells[base],
                    metric,
                    format!("baseline: {}", short(&cells[base])),
                ),
            ];
            let title = format!("Learning curve, {} vs baseline", short(&cells[sup]));
            band_chart(&dir.join(&file), &title, "episode", y_label, &series)?;
            ctx.figures.push((file, format!("{title}: {y_label}")));
        }
        for (m, metric) in analysis.metrics.iter().enumerate().take(2) {
            let file = format!("km_{}_cell{sup}.svg", metric.name);
            let series = [sup, base].map(|c| BandSeries {
                label: format!(
                    "{}: {}",
                    if c == sup { "supervised" } else { "baseline" },
                    short(&cells[c])
                ),
                points: km_steps(&analysis.summaries[c][m].curve, metric.horizon),
            });
            let title = format!(
                "Fraction with {} by episode (Kaplan–Meier, 95% log-log band)",
                metric.name
            );
            band_chart(
                &dir.join(&file),
                &title,
                "episode",
                "fraction of runs",
                &series,
            )?;
            ctx.figures
                .push((file, format!("{title}: {} vs baseline", short(&cells[sup]))));
        }
    }
    for (m, metric) in analysis.metrics.iter().enumerate().take(2) {
        let file = format!("distribution_{}.svg", metric.name);
        let dists: Vec<Distribution> = cells
            .iter()
            .map(|c| {
                let s = &analysis.summaries[c.id][m];
                Distribution {
                    label: c.id.to_string(),
                    observed: s.observed_values.clone(),
                    censored: s.n - s.n_observed,
                }
            })
            .collect();
        let title = format!("Distribution of {} per cell (converged runs)", metric.name);
        distribution_chart(
            &dir.join(&file),
            &title,
            metric.unit,
            metric.horizon,
            &dists,
        )?;
        ctx.figures.push((file, title));
    }
    heat_map_figure(dir, experiment, analysis, ctx)?;
    if !grid {
        impulse_figures(dir, experiment, rows, ctx)?;
    }
    Ok(())
}

fn heat_map_figure(
    dir: &Path,
    experiment: &Experiment,
    analysis: &Analysis,
    ctx: &mut Context,
) -> Result<()> {
    let spec = experiment.spec();
    let a = &spec.axes;
    let mut axes: Vec<(&str, Vec<String>)> = Vec::new();
    let text = |v: &Option<Vec<f64>>| {
        v.as_ref()
            .map(|v| v.iter().map(|x| x.to_string()).collect::<Vec<_>>())
    };
    for (name, values) in [
        ("epsilon", text(&a.epsilon)),
        ("alpha", text(&a.alpha)),
        ("gamma", text(&a.gamma)),
        ("supervisor_fraction", text(&a.supervisor_fraction)),
        ("waypoints", a.waypoints.clone()),
    ] {
        if let Some(v) = values.filter(|v| v.len() > 1) {
            axes.push((name, v));
        }
    }
    if axes.len() != 2 {
        return Ok(());
    }
    let value_of = |c: &Cell, axis: &str| -> String {
        match axis {
            "epsilon" => c.epsilon.to_string(),
            "alpha" => c.alpha.to_string(),
            "gamma" => c.gamma.to_string(),
            "supervisor_fraction" => c.supervisor_fraction.to_string(),
            _ => c.waypoints.clone().unwrap_or_default(),
        }
    };
    let (x_axis, x_values) = &axes[0];
    let (y_axis, y_values) = &axes[1];
    let horizon = analysis.metrics[0].horizon;
    let values: Vec<Vec<f64>> = y_values
        .iter()
        .map(|y| {
            x_values
                .iter()
                .map(|x| {
                    experiment
                        .cells()
                        .iter()
                        .find(|c| {
                            let matches = |axis: &str, v: &String| {
                                // A baseline has no waypoints: it stands for every set at f = 0.
                                value_of(c, axis) == *v || (axis == "waypoints" && c.is_baseline())
                            };
                            matches(x_axis, x) && matches(y_axis, y)
                        })
                        .map_or(f64::NAN, |c| analysis.summaries[c.id][0].km_median.value)
                })
                .collect()
        })
        .collect();
    let file = "heatmap_e_conv.svg".to_string();
    let title = format!("Median episodes to convergence over {x_axis} × {y_axis}");
    heat_map(
        &dir.join(&file),
        &title,
        x_axis,
        x_values,
        y_axis,
        y_values,
        &values,
        "median E_conv",
        &format!("> {}", fmt(horizon, 0)),
    )?;
    ctx.figures.push((file, title));
    Ok(())
}

fn impulse_figures(
    dir: &Path,
    experiment: &Experiment,
    rows: &[RunRow],
    ctx: &mut Context,
) -> Result<()> {
    let spec = experiment.spec();
    let params = spec.cartpole.params;
    let d = design(&params, &spec.lq).map_err(|e| Error::Input(format!("LQ design: {e}")))?;
    let lq = LqController::new(&d, params.force_magnitude);
    let mut theta_series = Vec::new();
    let mut force_series = Vec::new();
    // The median-seed RL policy of the most supervised cell: runs ordered by their 5° recovery
    // (never = last), then by their final evaluation's longest run in U (longer first).
    let cell = experiment
        .cells()
        .iter()
        .filter(|c| !c.is_baseline())
        .max_by(|a, b| {
            a.supervisor_fraction
                .total_cmp(&b.supervisor_fraction)
                .then(b.id.cmp(&a.id))
        })
        .or_else(|| experiment.cells().first());
    if let Some(cell) = cell {
        let mut runs: Vec<&RunRow> = rows.iter().filter(|r| r.cell_id == cell.id).collect();
        runs.sort_by_key(|r| {
            (
                r.recovery_5deg.unwrap_or(u32::MAX),
                std::cmp::Reverse(r.final_longest_upright.unwrap_or(0)),
                r.replicate,
            )
        });
        if let Some(run) = runs.get(runs.len() / 2) {
            let training = experiment
                .cartpole_training(cell)
                .expect("a cart-pole sweep");
            let (_, q) = training.run_with_table(&experiment.seeds(cell, run.replicate), |_| {});
            let (mut th, mut f) = (Vec::new(), Vec::new());
            let r = training.recovery(&q, |k, s, force| {
                let t = k as f64 * params.dt;
                th.push((t, crate::env::cartpole::wrap_angle(s.theta).to_degrees()));
                f.push((t, force));
            });
            let label = format!(
                "RL greedy policy (cell {}, replicate {}, the median run)",
                cell.id, run.replicate
            );
            ctx.rl_recovery = Some((label.clone(), r.steps_2deg, r.steps_5deg));
            theta_series.push((label.clone(), th));
            force_series.push((label, f));
        }
    }
    for (variant, label) in [
        (LqVariant::Clamped, "LQ clamped to ±10 N"),
        (LqVariant::Unclamped, "LQ unclamped"),
        (LqVariant::Nearest, "LQ nearest action"),
    ] {
        let (mut th, mut f) = (Vec::new(), Vec::new());
        let r = run_recovery(
            &params,
            |s| lq.force(s, variant),
            |k, s, force| {
                let t = k as f64 * params.dt;
                th.push((t, crate::env::cartpole::wrap_angle(s.theta).to_degrees()));
                f.push((t, force));
            },
        );
        ctx.lq_recovery
            .push((label.to_string(), r.steps_2deg, r.steps_5deg));
        theta_series.push((label.to_string(), th));
        force_series.push((label.to_string(), f));
    }
    let file = "impulse_theta.svg".to_string();
    let title = "Response to a 75°/s impulse: pole angle (paper Fig. 8)".to_string();
    line_chart(
        &dir.join(&file),
        &title,
        ("time (s)", "θ (degrees)"),
        &theta_series,
        &[(2.0, "±2° band"), (-2.0, "")],
        SeriesLabelPosition::LowerRight,
    )?;
    ctx.figures.push((file, title));
    let file = "impulse_force.svg".to_string();
    let title = "Response to a 75°/s impulse: force applied (paper Fig. 9)".to_string();
    line_chart(
        &dir.join(&file),
        &title,
        ("time (s)", "force (N)"),
        &force_series,
        &[],
        SeriesLabelPosition::UpperRight,
    )?;
    ctx.figures.push((file, title));
    Ok(())
}
