//! The report model: every number, sentence, warning and figure of a report, computed once from
//! the experiment, its runs and its curves. The renderers (Markdown, CSV, JSON, SVG) only format
//! what is here.

use std::fmt::Write as _;
use std::sync::atomic::AtomicBool;

use crate::control::lq::LqVariant;
use crate::control::{Recovery, run_recovery};
use crate::env::cartpole::{CartPoleState, wrap_angle};
use crate::named::Named;
use crate::spec::{Axis, PAPER, Task, canonical};
use crate::stats::bootstrap::BootstrapConfig;
use crate::sweep::{Cell, CurveMetric, Experiment, RunRecord, World};

use super::analysis::{Analysis, Comparison, analyse};
use super::data::CurveRow;
use super::metric::Metric;
use super::text::{fmt, fmt_p, interval, median, percent};

/// One line with a band: points (x, centre, lower, upper).
#[derive(Debug, Clone, PartialEq)]
pub struct BandSeries {
    /// Legend label.
    pub label: String,
    /// Points in x order.
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// One cell's distribution in a [`Chart::Distribution`].
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    /// Axis label.
    pub label: String,
    /// Observed values, sorted.
    pub observed: Vec<f64>,
    /// Runs censored (never observed within the horizon).
    pub censored: u64,
}

/// Where a line chart's legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegendPlace {
    /// Lower right.
    LowerRight,
    /// Upper right.
    UpperRight,
}

/// A figure's content: what to draw, never how.
#[derive(Debug, Clone, PartialEq)]
pub enum Chart {
    /// Lines with bands (learning curves, Kaplan–Meier curves).
    Bands {
        /// Title.
        title: String,
        /// x axis label.
        x_label: String,
        /// y axis label.
        y_label: String,
        /// The series.
        series: Vec<BandSeries>,
    },
    /// Box plots of observed values per cell.
    Distribution {
        /// Title.
        title: String,
        /// y axis label.
        y_label: String,
        /// The metric's horizon (top of the y axis).
        horizon: f64,
        /// One box per cell.
        cells: Vec<Distribution>,
    },
    /// A heat map of `values[y][x]`.
    HeatMap {
        /// Title.
        title: String,
        /// x axis name.
        x_name: String,
        /// x tick labels.
        x_labels: Vec<String>,
        /// y axis name.
        y_name: String,
        /// y tick labels.
        y_labels: Vec<String>,
        /// Values (NaN = undefined).
        values: Vec<Vec<f64>>,
        /// What the colour shows.
        value_name: String,
        /// Text of an undefined cell.
        undefined_text: String,
    },
    /// Plain lines, e.g. an impulse response.
    Lines {
        /// Title.
        title: String,
        /// x axis label.
        x_label: String,
        /// y axis label.
        y_label: String,
        /// (label, points) per line.
        series: Vec<(String, Vec<(f64, f64)>)>,
        /// Dashed horizontal lines (y, legend label; empty label = no legend entry).
        reference_lines: Vec<(f64, String)>,
        /// Legend position.
        legend: LegendPlace,
    },
}

/// A figure of the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File name under `figures/`.
    pub file: String,
    /// Caption.
    pub caption: String,
    /// Content.
    pub chart: Chart,
}

/// A finding: one comparison in plain language, with what limits it.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The metric.
    pub metric: Metric,
    /// The supervised cell.
    pub cell_id: usize,
    /// Its baseline.
    pub baseline_id: usize,
    /// The sentence, with its intervals.
    pub text: String,
    /// What a reader should keep in mind.
    pub warnings: Vec<String>,
}

/// One controller's response to the 75°/s impulse.
#[derive(Debug, Clone, PartialEq)]
pub struct ImpulseResult {
    /// Who: an LQ variant, or `None` for the learned policy.
    pub lq: Option<LqVariant>,
    /// Label in tables and legends.
    pub label: String,
    /// The recovery.
    pub recovery: Recovery,
}

/// The cells the "paper vs here" table compares, when the sweep has them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PaperCells {
    /// ε = 0.1, α = 1, γ = 0.95, the `paper` waypoints at f = 1.
    pub supervised: usize,
    /// Its baseline.
    pub baseline: usize,
}

/// Facts of the sweep a report states.
#[derive(Debug, Clone, PartialEq)]
pub struct Meta {
    /// The sweep's name.
    pub name: String,
    /// What was trained.
    pub task: Task,
    /// The spec hash.
    pub spec_hash: String,
    /// Master seed.
    pub master_seed: u64,
    /// Replicates per cell.
    pub replicates: u32,
    /// Training budget.
    pub episodes: u32,
    /// Runs in runs.csv.
    pub runs: usize,
    /// Environment steps over all runs.
    pub env_steps: u64,
    /// The bootstrap settings.
    pub bootstrap: BootstrapConfig,
}

/// Everything a report shows.
#[derive(Debug, Clone)]
pub struct ReportModel {
    /// Facts of the sweep.
    pub meta: Meta,
    /// The cells.
    pub cells: Vec<Cell>,
    /// Every number.
    pub analysis: Analysis,
    /// The comparisons in words, in report order (by metric, then cell).
    pub findings: Vec<Finding>,
    /// The grid world's "paper vs here" cells.
    pub paper: Option<PaperCells>,
    /// The cart-pole impulse responses: the learned median-seed policy, then the LQ variants.
    pub impulse: Vec<ImpulseResult>,
    /// The figures, in report order.
    pub figures: Vec<Figure>,
}

impl ReportModel {
    /// Computes the report of `experiment` from its runs and curves; `None` when `stop` was set
    /// before it finished.
    pub fn build(
        experiment: &Experiment,
        runs: &[RunRecord],
        curves: &[CurveRow],
        stop: &AtomicBool,
    ) -> Option<Self> {
        let spec = experiment.spec();
        let cells = experiment.cells().to_vec();
        let bootstrap = BootstrapConfig {
            resamples: spec.report.bootstrap_resamples,
            confidence: spec.report.confidence,
            seed: spec.report.bootstrap_seed,
        };
        let analysis = analyse(
            spec.task,
            spec.episodes,
            &cells,
            runs,
            &bootstrap,
            spec.report.aa_splits,
            stop,
        )?;
        let meta = Meta {
            name: spec.name.clone(),
            task: spec.task,
            spec_hash: canonical::hash(spec),
            master_seed: spec.seed,
            replicates: spec.replicates,
            episodes: spec.episodes,
            runs: runs.len(),
            env_steps: runs.iter().map(|r| r.total_steps).sum(),
            bootstrap,
        };
        let findings = findings(&meta, &cells, &analysis);
        let paper = paper_cells(experiment);
        let traces = impulse_traces(experiment, runs);
        let mut model = ReportModel {
            meta,
            cells,
            analysis,
            findings,
            paper,
            impulse: traces.iter().map(|t| t.result.clone()).collect(),
            figures: Vec::new(),
        };
        model.figures = figures(experiment, &model, curves);
        model.figures.extend(impulse_figures(traces));
        Some(model)
    }

    /// The confidence level as a percentage ("95").
    pub fn percent(&self) -> String {
        percent(self.meta.bootstrap.confidence)
    }
}

fn cell_name(cell: &Cell) -> String {
    let mut s = format!(
        "ε={} α={} γ={} f={}",
        cell.epsilon, cell.alpha, cell.gamma, cell.supervisor_fraction
    );
    if let Some(w) = &cell.waypoints {
        let _ = write!(s, " waypoints `{w}`");
    }
    s
}

/// A cell's name in tables: its parameters, waypoints quoted.
pub fn cell_title(cell: &Cell) -> String {
    cell_name(cell)
}

fn supervisor_name(task: Task, cell: &Cell) -> String {
    match (&cell.waypoints, task) {
        (Some(w), _) => format!("waypoints `{w}` (f = {})", cell.supervisor_fraction),
        (None, Task::Gridworld) => format!("f = {}", cell.supervisor_fraction),
        (None, _) => format!("LQ advice (f = {})", cell.supervisor_fraction),
    }
}

fn findings(meta: &Meta, cells: &[Cell], analysis: &Analysis) -> Vec<Finding> {
    let mut out = Vec::new();
    for &metric in &analysis.metrics {
        for c in analysis.comparisons.iter().filter(|c| c.metric == metric) {
            out.push(finding(meta, cells, analysis, c));
        }
    }
    out
}

fn finding(meta: &Meta, cells: &[Cell], analysis: &Analysis, c: &Comparison) -> Finding {
    let m = analysis
        .metrics
        .iter()
        .position(|&m| m == c.metric)
        .unwrap_or(0);
    let sup = &analysis.summaries[c.cell_id][m];
    let base = &analysis.summaries[c.baseline_id][m];
    let h = c.horizon;
    let cell = &cells[c.cell_id];
    let medians = match (
        sup.km_median.value.is_finite(),
        base.km_median.value.is_finite(),
    ) {
        (true, true) => {
            let verb = if c.delta_median.hi < 0.0 {
                "cut the median"
            } else if c.delta_median.lo > 0.0 {
                "raised the median"
            } else {
                "did not clearly change the median"
            };
            format!(
                "{verb}: {} → {} (Δ {})",
                median(&base.km_median, h),
                median(&sup.km_median, h),
                interval(&c.delta_median, 1)
            )
        }
        (true, false) => format!(
            "reached a median of {} where the baseline's is not reached (> {})",
            median(&sup.km_median, h),
            fmt(h, 0)
        ),
        (false, true) => format!(
            "did not reach a median within {} where the baseline's is {}",
            fmt(h, 0),
            median(&base.km_median, h)
        ),
        (false, false) => format!(
            "reached no median within {} (neither did the baseline)",
            fmt(h, 0)
        ),
    };
    let text = format!(
        "**{}**, ε = {}: {}; {}/{} runs reached it ({}) vs {}/{} ({}); restricted mean {} vs {} (Δ {}); \
         P(supervised sooner) {}; log-rank p {} (Holm {}).",
        supervisor_name(meta.task, cell),
        cell.epsilon,
        medians,
        sup.n_observed,
        sup.n,
        interval(&sup.fraction, 3),
        base.n_observed,
        base.n,
        interval(&base.fraction, 3),
        fmt(sup.rmst.value, 1),
        fmt(base.rmst.value, 1),
        interval(&c.delta_rmst, 1),
        interval(&c.prob_improvement, 3),
        fmt_p(c.logrank_p),
        fmt_p(c.p_holm),
    );
    let replicates = meta.replicates;
    let mut warnings = Vec::new();
    if let Some(note) = &c.note {
        warnings.push(note.clone());
    } else if u64::from(replicates) < 30 {
        warnings.push(format!(
            "only {replicates} replicates per cell: intervals are wide"
        ));
    }
    for (who, m) in [("baseline", base), ("supervised", sup)] {
        if m.n_observed * 2 < m.n {
            warnings.push(format!("over half of the {who} runs are censored: read the restricted means and fractions, not the medians"));
        }
    }
    if let Some(n) = c.seeds_for_80pct_power
        && n > u64::from(replicates)
    {
        warnings.push(format!("the effect is small for {replicates} replicates: about {n} per cell are needed for 80% power"));
    }
    if c.delta_rmst.lo <= 0.0 && c.delta_rmst.hi >= 0.0 {
        warnings.push("the interval of the RMST difference includes 0".to_string());
    }
    Finding {
        metric: c.metric,
        cell_id: c.cell_id,
        baseline_id: c.baseline_id,
        text,
        warnings,
    }
}

/// The cells of the paper's grid experiment (ε = 0.1, α = 1, γ = 0.95, paper map, `paper`
/// waypoints at f = 1, and its baseline), when the sweep has them.
fn paper_cells(experiment: &Experiment) -> Option<PaperCells> {
    let spec = experiment.spec();
    if spec.task != Task::Gridworld || !spec.paper_map() {
        return None;
    }
    let cells = experiment.cells();
    let default_grid = |c: &Cell| c.epsilon == 0.1 && c.alpha == 1.0 && c.gamma == 0.95;
    let supervised = cells.iter().find(|c| {
        default_grid(c) && c.supervisor_fraction == 1.0 && c.waypoints.as_deref() == Some(PAPER)
    })?;
    let baseline = cells.iter().find(|c| default_grid(c) && c.is_baseline())?;
    Some(PaperCells {
        supervised: supervised.id,
        baseline: baseline.id,
    })
}

/// "ε=0.1 f=1 paper": a cell in legends.
fn short(cell: &Cell) -> String {
    match &cell.waypoints {
        Some(w) => format!("ε={} f={} {w}", cell.epsilon, cell.supervisor_fraction),
        None => format!("ε={} f={}", cell.epsilon, cell.supervisor_fraction),
    }
}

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

fn curve_series(
    curves: &[CurveRow],
    cell: &Cell,
    metric: CurveMetric,
    label: String,
) -> BandSeries {
    BandSeries {
        label,
        points: curves
            .iter()
            .filter(|c| c.cell_id == cell.id && c.is(metric))
            .map(|c| (f64::from(c.episode_last), c.mean, c.mean_lo, c.mean_hi))
            .collect(),
    }
}

fn figures(experiment: &Experiment, model: &ReportModel, curves: &[CurveRow]) -> Vec<Figure> {
    let cells = &model.cells;
    let analysis = &model.analysis;
    let pct = model.percent();
    let mut figures = Vec::new();
    let pairs: Vec<(usize, usize)> = analysis
        .comparisons
        .iter()
        .filter(|c| c.metric == Metric::EConv)
        .map(|c| (c.cell_id, c.baseline_id))
        .collect();
    for &(sup, base) in &pairs {
        for &metric in experiment.curve_metrics() {
            // curves.csv holds 95% t-intervals whatever the report's confidence level.
            let y_label = format!("{} (mean, 95% band)", metric.label());
            let file = format!("learning_curve_{}_cell{sup}.svg", metric.name());
            let series = vec![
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
            figures.push(Figure {
                file,
                caption: format!("{title}: {y_label}"),
                chart: Chart::Bands {
                    title,
                    x_label: "episode".into(),
                    y_label,
                    series,
                },
            });
        }
        for (m, metric) in analysis.metrics.iter().enumerate().take(2) {
            let series = [sup, base]
                .map(|c| BandSeries {
                    label: format!(
                        "{}: {}",
                        if c == sup { "supervised" } else { "baseline" },
                        short(&cells[c])
                    ),
                    points: km_steps(&analysis.summaries[c][m].curve, analysis.horizons[m]),
                })
                .to_vec();
            let title = format!(
                "Fraction with {} by episode (Kaplan–Meier, {pct}% log-log band)",
                metric.name()
            );
            figures.push(Figure {
                file: format!("km_{}_cell{sup}.svg", metric.name()),
                caption: format!("{title}: {} vs baseline", short(&cells[sup])),
                chart: Chart::Bands {
                    title,
                    x_label: "episode".into(),
                    y_label: "fraction of runs".into(),
                    series,
                },
            });
        }
    }
    for (m, metric) in analysis.metrics.iter().enumerate().take(2) {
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
        let title = format!(
            "Distribution of {} per cell (converged runs)",
            metric.name()
        );
        figures.push(Figure {
            file: format!("distribution_{}.svg", metric.name()),
            caption: title.clone(),
            chart: Chart::Distribution {
                title,
                y_label: metric.unit().into(),
                horizon: analysis.horizons[m],
                cells: dists,
            },
        });
    }
    figures.extend(heat_map(experiment, analysis));
    figures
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
        c.value_text(axis) == *v || (axis == Axis::Waypoints && c.is_baseline())
    };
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
                        .map_or(f64::NAN, |c| analysis.summaries[c.id][0].km_median.value)
                })
                .collect()
        })
        .collect();
    let title = format!(
        "Median episodes to convergence over {} × {}",
        x_axis.name(),
        y_axis.name()
    );
    Some(Figure {
        file: "heatmap_e_conv.svg".into(),
        caption: title.clone(),
        chart: Chart::HeatMap {
            title,
            x_name: x_axis.name().into(),
            x_labels: x_values.clone(),
            y_name: y_axis.name().into(),
            y_labels: y_values.clone(),
            values,
            value_name: "median E_conv".into(),
            undefined_text: format!("> {}", fmt(analysis.horizons[0], 0)),
        },
    })
}

/// The supervised cell whose learned policy the impulse figures show: the most supervised
/// (the first of equal f), else the first cell.
fn impulse_cell(experiment: &Experiment) -> Option<&Cell> {
    experiment
        .cells()
        .iter()
        .filter(|c| !c.is_baseline())
        .max_by(|a, b| {
            a.supervisor_fraction
                .total_cmp(&b.supervisor_fraction)
                .then(b.id.cmp(&a.id))
        })
        .or_else(|| experiment.cells().first())
}

/// The median-seed run of the impulse cell: runs ordered by their 5° recovery (never = last),
/// then by their final evaluation's longest run in U (longer first).
fn median_run<'r>(
    experiment: &Experiment,
    runs: &'r [RunRecord],
) -> Option<(&'r RunRecord, usize)> {
    let cell = impulse_cell(experiment)?;
    let mut mine: Vec<&RunRecord> = runs.iter().filter(|r| r.cell_id == cell.id).collect();
    mine.sort_by_key(|r| {
        let c = r.cartpole.unwrap_or_default();
        (
            c.recovery_5deg.unwrap_or(u32::MAX),
            std::cmp::Reverse(c.final_longest_upright),
            r.replicate,
        )
    });
    mine.get(mine.len() / 2).map(|r| (*r, cell.id))
}

type Trace = Vec<(f64, f64)>;

/// One controller's impulse response: its recovery and its θ (degrees) and force traces.
struct ImpulseTrace {
    result: ImpulseResult,
    theta: Trace,
    force: Trace,
}

/// The impulse traces of the median-seed learned policy and of each LQ variant.
fn impulse_traces(experiment: &Experiment, runs: &[RunRecord]) -> Vec<ImpulseTrace> {
    let World::CartPole { lq, .. } = experiment.world() else {
        return Vec::new();
    };
    let params = experiment.spec().cartpole.params;
    let mut out = Vec::new();
    if let Some((run, cell_id)) = median_run(experiment, runs) {
        let cell = &experiment.cells()[cell_id];
        let training = experiment
            .cartpole_training(cell)
            .expect("a cart-pole experiment");
        let replay = experiment.replay(cell, run.replicate, |_| {});
        let q = replay.policy.expect("a cart-pole replay has a policy");
        let (mut theta, mut force) = (Vec::new(), Vec::new());
        let recovery = training.recovery(&q, recorder(params.dt, &mut theta, &mut force));
        let label = format!(
            "RL greedy policy (cell {}, replicate {}, the median run)",
            cell.id, run.replicate
        );
        out.push(ImpulseTrace {
            result: ImpulseResult {
                lq: None,
                label,
                recovery,
            },
            theta,
            force,
        });
    }
    let magnitude = params.force_magnitude;
    for (variant, label) in [
        (LqVariant::Clamped, format!("LQ clamped to ±{magnitude} N")),
        (LqVariant::Unclamped, "LQ unclamped".to_string()),
        (LqVariant::Nearest, "LQ nearest action".to_string()),
    ] {
        let (mut theta, mut force) = (Vec::new(), Vec::new());
        let recovery = run_recovery(
            &params,
            |s| lq.force(s, variant),
            recorder(params.dt, &mut theta, &mut force),
        );
        out.push(ImpulseTrace {
            result: ImpulseResult {
                lq: Some(variant),
                label,
                recovery,
            },
            theta,
            force,
        });
    }
    out
}

/// Records θ (degrees) and the force against time.
fn recorder<'a>(
    dt: f64,
    theta: &'a mut Trace,
    force: &'a mut Trace,
) -> impl FnMut(usize, &CartPoleState, f64) + 'a {
    move |k, s, f| {
        let t = k as f64 * dt;
        theta.push((t, wrap_angle(s.theta).to_degrees()));
        force.push((t, f));
    }
}

/// Paper Fig. 8 and 9: θ and the force after the impulse, every controller on one chart.
fn impulse_figures(traces: Vec<ImpulseTrace>) -> Vec<Figure> {
    if traces.is_empty() {
        return Vec::new();
    }
    let mut theta = Vec::new();
    let mut force = Vec::new();
    for t in traces {
        theta.push((t.result.label.clone(), t.theta));
        force.push((t.result.label, t.force));
    }
    let theta_title = "Response to a 75°/s impulse: pole angle (paper Fig. 8)".to_string();
    let force_title = "Response to a 75°/s impulse: force applied (paper Fig. 9)".to_string();
    vec![
        Figure {
            file: "impulse_theta.svg".into(),
            caption: theta_title.clone(),
            chart: Chart::Lines {
                title: theta_title,
                x_label: "time (s)".into(),
                y_label: "θ (degrees)".into(),
                series: theta,
                reference_lines: vec![(2.0, "±2° band".into()), (-2.0, String::new())],
                legend: LegendPlace::LowerRight,
            },
        },
        Figure {
            file: "impulse_force.svg".into(),
            caption: force_title.clone(),
            chart: Chart::Lines {
                title: force_title,
                x_label: "time (s)".into(),
                y_label: "force (N)".into(),
                series: force,
                reference_lines: Vec::new(),
                legend: LegendPlace::UpperRight,
            },
        },
    ]
}
