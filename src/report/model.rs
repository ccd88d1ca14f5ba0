//! The report model: every number, sentence, warning and figure of a report, computed once from
//! the experiment, its runs and its curves. The renderers (Markdown, CSV, JSON, SVG) only format
//! what is here.

use std::fmt::Write as _;
use std::sync::atomic::AtomicBool;

use crate::control::battery::{Battery, battery};
use crate::control::lq::LqVariant;
use crate::control::run_recovery;
use crate::env::cartpole::{CartPoleState, wrap_angle};
use crate::env::gridworld::Action;
use crate::named::Named;
use crate::spec::{Axis, PAPER, Task, canonical};
use crate::stats::bootstrap::BootstrapConfig;
use crate::sweep::{Cell, CurveMetric, Experiment, RunRecord, World};
use crate::train::Bootstrap;
use crate::train::cartpole::entry_commands;

use super::analysis::{Analysis, Caveat, Comparison, analyse};
use super::data::{CurveRow, ImpulseRow};
use super::metric::{Measure, Metric};
use super::sequential::{self, SequentialPlan};
use super::text::{fmt, fmt_p, interval, median, percent};
use super::values::ValueComparison;
use crate::stats::power::SeedsForPower;

/// One line with a band: points (x, centre, lower, upper).
#[derive(Debug, Clone, PartialEq)]
pub struct BandSeries {
    /// Legend label.
    pub label: String,
    /// Points in x order.
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// One box of a [`Chart::Distribution`].
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    /// Axis label.
    pub label: String,
    /// Observed values, sorted.
    pub observed: Vec<f64>,
    /// Runs censored (never observed within the horizon).
    pub censored: u64,
    /// Whether the cell is supervised (drawn in the supervised colour) or a baseline.
    pub supervised: bool,
}

/// Where a chart's legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegendPlace {
    /// Lower right.
    LowerRight,
    /// Upper right.
    UpperRight,
}

/// A waypoint drawn on a map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MapArrow {
    /// Row.
    pub row: usize,
    /// Column.
    pub col: usize,
    /// The advised action.
    pub action: Action,
}

/// One series of a [`Chart::Axis`]: an estimate (centre, lower, upper) at each of the axis's
/// values, `None` where the series has no cell there. A centre or upper end that is not finite
/// (a median never reached) is drawn as reaching past the horizon.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisSeries {
    /// Legend label.
    pub label: String,
    /// One point per axis value.
    pub points: Vec<Option<(f64, f64, f64)>>,
}

/// A figure's content: what to draw, never how.
#[derive(Debug, Clone, PartialEq)]
pub enum Chart {
    /// Estimates with intervals against the values of one swept axis, one series per arm.
    Axis {
        /// Title.
        title: String,
        /// The axis's name.
        x_name: String,
        /// Its values, in the spec's order.
        x_labels: Vec<String>,
        /// y axis label.
        y_label: String,
        /// The series (supervised, baseline).
        series: Vec<AxisSeries>,
        /// The metric's horizon (the budget).
        horizon: f64,
    },
    /// Lines with bands (learning curves, Kaplan–Meier curves, impulse responses over seeds).
    Bands {
        /// Title.
        title: String,
        /// x axis label.
        x_label: String,
        /// y axis label.
        y_label: String,
        /// The series.
        series: Vec<BandSeries>,
        /// A logarithmic y axis.
        log_y: bool,
        /// Dashed horizontal lines (y, legend label).
        references: Vec<(f64, String)>,
    },
    /// Box plots of observed values per cell.
    Distribution {
        /// Title.
        title: String,
        /// y axis label.
        y_label: String,
        /// Top of the y axis (a metric's horizon).
        horizon: f64,
        /// One box per cell.
        cells: Vec<Distribution>,
        /// Dashed horizontal lines (y, legend label), e.g. the LQ controllers' values.
        references: Vec<(f64, String)>,
        /// Whether the values are times to an event, some of them censored (the chart then says
        /// how many per cell); false for per-run values such as tolerances.
        censoring: bool,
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
    /// Plain lines, e.g. one impulse response.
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
    /// The grid map with its walls, S and G, one optimal path and the waypoints.
    Map {
        /// Title.
        title: String,
        /// The map, one string per row (`S`, `G`, `.`, `#`).
        rows: Vec<String>,
        /// One optimal path's cells, S first.
        path: Vec<(usize, usize)>,
        /// The waypoints.
        arrows: Vec<MapArrow>,
    },
}

/// Where a figure goes in the report: the headline figures beside the findings, the rest in
/// the figures section.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placement {
    /// After the findings (the map, the figures across a swept axis).
    Findings,
    /// In the figures section.
    Figures,
}

/// A figure of the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File name under `figures/`.
    pub file: String,
    /// Where the report shows it.
    pub placement: Placement,
    /// Caption.
    pub caption: String,
    /// Content.
    pub chart: Chart,
}

/// A finding: one comparison in plain language, with what limits it.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The metric or measure (by name).
    pub metric: &'static str,
    /// The supervised cell.
    pub cell_id: usize,
    /// Its baseline.
    pub baseline_id: usize,
    /// The sentence, with its intervals.
    pub text: String,
    /// What a reader should keep in mind.
    pub warnings: Vec<String>,
}

/// One LQ variant's battery and impulse response (computed once per sweep).
#[derive(Debug, Clone, PartialEq)]
pub struct LqResult {
    /// The variant.
    pub variant: LqVariant,
    /// Label in tables and legends.
    pub label: String,
    /// The battery.
    pub battery: Battery,
    /// θ (degrees) against time after the 75°/s impulse.
    pub theta: Vec<(f64, f64)>,
    /// x (m) against time after the impulse.
    pub x: Vec<(f64, f64)>,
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
    /// The bootstrap rule at advised states (grid world).
    pub bootstrap_rule: Bootstrap,
    /// Cart-pole: evaluation period and starts.
    pub evaluation: Option<(u32, u32)>,
    /// The cart-pole's force magnitude (N).
    pub force: f64,
    /// A draft report (fewer resamples than the spec asks for).
    pub draft: bool,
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
    /// Warnings about a cell's metric that are not about one comparison (censoring at the
    /// horizon), as (cell, metric name, text).
    pub notes: Vec<(usize, &'static str, String)>,
    /// The grid world's "paper vs here" cells.
    pub paper: Option<PaperCells>,
    /// Cart-pole: the LQ controllers' batteries.
    pub lq: Vec<LqResult>,
    /// The figures, in report order.
    pub figures: Vec<Figure>,
    /// Sequential replication's plan, when the spec asks for it.
    pub sequential: Option<SequentialPlan>,
}

impl ReportModel {
    /// Computes the report of `experiment` from its runs, curves and impulse responses; `None`
    /// when `stop` was set before it finished.
    pub fn build(
        experiment: &Experiment,
        runs: &[RunRecord],
        curves: &[CurveRow],
        impulse: &[ImpulseRow],
        options: &ReportOptions,
        stop: &AtomicBool,
    ) -> Option<Self> {
        let spec = experiment.spec();
        let cells = experiment.cells().to_vec();
        let bootstrap = BootstrapConfig {
            resamples: options
                .draft_resamples
                .unwrap_or(spec.report.bootstrap_resamples),
            confidence: spec.report.confidence,
            seed: spec.report.bootstrap_seed,
        };
        let analysis = analyse(experiment, runs, &bootstrap, spec.report.aa_splits, stop)?;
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
            bootstrap_rule: spec.agent.bootstrap,
            evaluation: spec
                .task
                .cartpole()
                .map(|t| (spec.cartpole_eval_every(t), spec.cartpole.eval_starts)),
            force: spec.cartpole.params.force_magnitude,
            draft: options.draft_resamples.is_some(),
        };
        let lq = lq_results(experiment);
        let mut model = ReportModel {
            findings: Vec::new(),
            notes: horizon_notes(&analysis),
            paper: paper_cells(experiment),
            meta,
            cells,
            analysis,
            lq,
            figures: Vec::new(),
            sequential: sequential::plan(experiment, runs, &bootstrap),
        };
        model.findings = findings(&model);
        model.figures = figures(experiment, &model, curves, impulse, runs, options);
        Some(model)
    }

    /// The confidence level as a percentage ("95").
    pub fn percent(&self) -> String {
        percent(self.meta.bootstrap.confidence)
    }
}

/// A cell's name in tables: its parameters, waypoints quoted.
pub fn cell_title(cell: &Cell) -> String {
    let mut s = format!(
        "ε={} α={} γ={} f={}",
        cell.epsilon, cell.alpha, cell.gamma, cell.supervisor_fraction
    );
    if let Some(w) = &cell.waypoints {
        let _ = write!(s, " waypoints `{w}`");
    }
    if let Some(k) = cell.advice_episodes {
        let _ = write!(s, " advice for {k} episodes");
    }
    if let Some(b) = cell.boxes {
        let _ = write!(s, " {b} boxes");
    }
    s
}

fn supervisor_name(task: Task, cell: &Cell) -> String {
    let mut s = match (&cell.waypoints, task) {
        (Some(w), _) => format!("waypoints `{w}` (f = {})", cell.supervisor_fraction),
        (None, Task::Gridworld) => format!("f = {}", cell.supervisor_fraction),
        (None, _) => format!("LQ advice (f = {})", cell.supervisor_fraction),
    };
    if let Some(k) = cell.advice_episodes {
        let _ = write!(s, " for the first {k} episodes");
    }
    if let Some(b) = cell.boxes.filter(|b| *b != Default::default()) {
        let _ = write!(s, ", {b} boxes");
    }
    s
}

/// Warnings about a metric piling up at its horizon: more than half of the observed values in
/// the last 10% of the horizon (docs/method.md §4: a degenerate endpoint).
fn horizon_notes(analysis: &Analysis) -> Vec<(usize, &'static str, String)> {
    let mut notes = Vec::new();
    for (c, summaries) in analysis.summaries.iter().enumerate() {
        for (m, s) in summaries.iter().enumerate() {
            let h = analysis.horizons[m];
            let late = s.observed_values.iter().filter(|&&v| v > 0.9 * h).count() as u64;
            if s.n_observed > 0 && 2 * late > s.n_observed {
                notes.push((
                    c,
                    analysis.metrics[m].name(),
                    format!(
                        "{late} of the {} observed values of {} fall in the last 10% of the horizon ({}): the endpoint piles up at the budget",
                        s.n_observed,
                        analysis.metrics[m].name(),
                        fmt(h, 0)
                    ),
                ));
            }
        }
    }
    notes
}

fn findings(model: &ReportModel) -> Vec<Finding> {
    let analysis = &model.analysis;
    let mut out = Vec::new();
    for &metric in &analysis.metrics {
        for c in analysis.comparisons.iter().filter(|c| c.metric == metric) {
            out.push(finding(model, c));
        }
    }
    for &measure in &analysis.measures {
        for c in analysis
            .value_comparisons
            .iter()
            .filter(|c| c.measure == measure)
        {
            out.push(value_finding(model, c));
        }
    }
    out
}

fn rule_note(model: &ReportModel, cell: &Cell) -> Option<String> {
    let partial = cell.supervisor_fraction > 0.0 && cell.supervisor_fraction < 1.0;
    (partial && model.meta.task == Task::Gridworld).then(|| {
        format!(
            "partial advice: the result depends on the bootstrap rule, here {} (docs/method.md §1)",
            model.meta.bootstrap_rule.name()
        )
    })
}

fn finding(model: &ReportModel, c: &Comparison) -> Finding {
    let analysis = &model.analysis;
    let meta = &model.meta;
    let m = analysis
        .metrics
        .iter()
        .position(|&m| m == c.metric)
        .unwrap_or(0);
    let sup = &analysis.summaries[c.cell_id][m];
    let base = &analysis.summaries[c.baseline_id][m];
    let h = c.horizon;
    let cell = &model.cells[c.cell_id];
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
    let mut warnings = Vec::new();
    let smaller = sup.n.min(base.n);
    if (2..30).contains(&smaller) {
        warnings.push(format!(
            "only {smaller} runs in the smaller arm: intervals are wide"
        ));
    }
    let delta_median_caveat = c
        .delta_median
        .caveat
        .filter(|_| sup.km_median.value.is_finite() && base.km_median.value.is_finite());
    let caveats = [
        ("Δ median", delta_median_caveat),
        ("Δ RMST", c.delta_rmst.caveat),
        ("P(sooner)", c.prob_improvement.caveat),
    ];
    let mut seen = Vec::new();
    for (what, caveat) in caveats {
        if let Some(k) = caveat {
            if k == Caveat::OneReplicate {
                if !seen.contains(&k) {
                    warnings.push(k.warning().to_string());
                }
            } else {
                warnings.push(format!("{what}: {}", k.warning()));
            }
            seen.push(k);
        }
    }
    for (who, m) in [("baseline", base), ("supervised", sup)] {
        if m.n_observed * 2 < m.n {
            warnings.push(format!("over half of the {who} runs are censored: read the restricted means and fractions, not the medians"));
        }
    }
    for (id, who) in [(c.baseline_id, "baseline"), (c.cell_id, "supervised")] {
        for (_, _, note) in model
            .notes
            .iter()
            .filter(|(cell, name, _)| *cell == id && *name == c.metric.name())
        {
            warnings.push(format!("{who}: {note}"));
        }
    }
    match c.seeds_for_80pct_power {
        Some(SeedsForPower::Needed(n)) if n > smaller && smaller >= 2 => warnings.push(format!(
            "the log-rank has under 80% power at this size: about {n} runs per cell would reach it (simulated from these samples)"
        )),
        Some(SeedsForPower::Beyond(max)) => warnings.push(format!(
            "the observed difference is too small to detect: the log-rank does not reach 80% power even with {max} runs per cell"
        )),
        _ => {}
    }
    if c.delta_rmst.lo <= 0.0 && c.delta_rmst.hi >= 0.0 {
        warnings.push("the interval of the RMST difference includes 0".to_string());
    }
    warnings.extend(rule_note(model, cell));
    Finding {
        metric: c.metric.name(),
        cell_id: c.cell_id,
        baseline_id: c.baseline_id,
        text,
        warnings,
    }
}

fn value_finding(model: &ReportModel, c: &ValueComparison) -> Finding {
    let analysis = &model.analysis;
    let m = analysis
        .measures
        .iter()
        .position(|&m| m == c.measure)
        .unwrap_or(0);
    let sup = &analysis.value_summaries[c.cell_id][m];
    let base = &analysis.value_summaries[c.baseline_id][m];
    let cell = &model.cells[c.cell_id];
    let text = format!(
        "**{}**, ε = {}: mean {} vs {} (Δ {}); median {} vs {}; P(supervised better) {}; Welch p {} (Holm {}).",
        supervisor_name(model.meta.task, cell),
        cell.epsilon,
        interval(&sup.mean, 2),
        interval(&base.mean, 2),
        interval(&c.delta_mean, 2),
        fmt(sup.median.value, 1),
        fmt(base.median.value, 1),
        interval(&c.prob_improvement, 3),
        fmt_p(c.welch_p),
        fmt_p(c.p_holm),
    );
    let mut warnings = Vec::new();
    for (what, caveat) in [
        ("Δ mean", c.delta_mean.caveat),
        ("P(better)", c.prob_improvement.caveat),
    ] {
        if let Some(k) = caveat {
            warnings.push(format!("{what}: {}", k.warning()));
        }
    }
    if c.delta_mean.lo <= 0.0 && c.delta_mean.hi >= 0.0 {
        warnings.push("the interval of the difference includes 0".to_string());
    }
    Finding {
        metric: c.measure.name(),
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
        default_grid(c)
            && c.supervisor_fraction == 1.0
            && c.waypoints.as_deref() == Some(PAPER)
            && c.advice_episodes.is_none()
    })?;
    let baseline = cells.iter().find(|c| default_grid(c) && c.is_baseline())?;
    Some(PaperCells {
        supervised: supervised.id,
        baseline: baseline.id,
    })
}

/// The LQ variants' batteries (docs/method.md §4: the same tests as the learned policies).
fn lq_results(experiment: &Experiment) -> Vec<LqResult> {
    let World::CartPole { lq, .. } = experiment.world() else {
        return Vec::new();
    };
    let params = experiment.spec().cartpole.params;
    lq_variants(params.force_magnitude)
        .into_iter()
        .map(|(variant, label)| {
            let (theta, x) = impulse_trace(&params, |s| lq.force(s, variant));
            LqResult {
                variant,
                label,
                battery: battery(&params, |s| lq.force(s, variant)),
                theta,
                x,
            }
        })
        .collect()
}

fn lq_variants(force: f64) -> [(LqVariant, String); 3] {
    [
        (LqVariant::Clamped, format!("LQ clamped to ±{force} N")),
        (LqVariant::Unclamped, "LQ unclamped".to_string()),
        (LqVariant::Nearest, "LQ nearest action".to_string()),
    ]
}

/// "ε=0.1 f=1 paper": a cell in legends.
pub fn short(cell: &Cell) -> String {
    let mut s = match &cell.waypoints {
        Some(w) => format!("ε={} f={} {w}", cell.epsilon, cell.supervisor_fraction),
        None => format!("ε={} f={}", cell.epsilon, cell.supervisor_fraction),
    };
    if let Some(k) = cell.advice_episodes {
        let _ = write!(s, " K={k}");
    }
    if let Some(b) = cell.boxes.filter(|b| *b != Default::default()) {
        let _ = write!(s, " {b}");
    }
    s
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

/// What a learning curve shows, for its caption: the greedy policy or the behaviour policy.
fn policy_of(metric: CurveMetric, task: Task) -> &'static str {
    match (metric, task) {
        (CurveMetric::EvalScore, _) => "greedy policy (no exploration, no supervisor)",
        (_, Task::Gridworld) => "behaviour policy (ε-greedy, waypoint advice taken)",
        _ => "behaviour policy (ε-greedy, the LQ's actions on advised exploration steps included)",
    }
}

fn figures(
    experiment: &Experiment,
    model: &ReportModel,
    curves: &[CurveRow],
    impulse: &[ImpulseRow],
    runs: &[RunRecord],
    options: &ReportOptions,
) -> Vec<Figure> {
    let cells = &model.cells;
    let analysis = &model.analysis;
    let task = model.meta.task;
    let pct = model.percent();
    let mut figures = axis_figures(experiment, model, curves);
    let across_axes = !figures.is_empty();
    figures.extend(map_figures(experiment));
    let pairs: Vec<(usize, usize)> = analysis
        .comparisons
        .iter()
        .filter(|c| c.metric == Metric::EConv)
        .map(|c| (c.cell_id, c.baseline_id))
        .collect();
    // Per-cell figures when asked for, or when no axis has two supervised values to overlay.
    let per_cell = options.per_cell_figures || !across_axes;
    for &(sup, base) in pairs.iter().filter(|_| per_cell) {
        let pair = [&cells[sup], &cells[base]];
        for &metric in experiment.curve_metrics() {
            figures.push(learning_curve_figure(
                experiment,
                model,
                curves,
                metric,
                &pair,
                format!("Learning curve, {} vs baseline", short(&cells[sup])),
                format!("learning_curve_{}_cell{sup:03}.svg", metric.name()),
            ));
        }
        for m in 0..analysis.metrics.len().min(2) {
            figures.push(km_figure(
                model,
                m,
                &pair,
                format!("{} vs baseline", short(&cells[sup])),
                format!("km_{}_cell{sup:03}.svg", analysis.metrics[m].name()),
                &pct,
            ));
        }
    }
    let labels = varying_labels(cells);
    let distribution = |m: usize, title: String, references: Vec<(f64, String)>| {
        let dists: Vec<Distribution> = cells
            .iter()
            .map(|c| {
                let s = &analysis.summaries[c.id][m];
                Distribution {
                    label: labels[c.id].clone(),
                    observed: s.observed_values.clone(),
                    censored: s.n - s.n_observed,
                    supervised: !c.is_baseline(),
                }
            })
            .collect();
        Chart::Distribution {
            title,
            y_label: analysis.metrics[m].unit().into(),
            horizon: analysis.horizons[m],
            cells: dists,
            references,
            censoring: true,
        }
    };
    for (m, metric) in analysis.metrics.iter().enumerate().take(2) {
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
    if task != Task::Gridworld {
        figures.extend(impulse_figures(model, impulse));
        if let Some(m) = analysis.metrics.iter().position(|&m| m == Metric::Catch) {
            let title = "Catch time after the 75°/s impulse per cell (greedy policies)".to_string();
            let references = model
                .lq
                .iter()
                .filter_map(|r| {
                    r.battery
                        .impulse
                        .catch
                        .map(|c| (f64::from(c), r.label.clone()))
                })
                .collect();
            figures.push(Figure {
                file: "distribution_catch_steps.svg".into(),
                placement: Placement::Figures,
                caption: format!("{title}; dashed: the LQ controllers"),
                chart: distribution(m, title, references),
            });
        }
        figures.extend(tolerance_figure(model, &labels));
        figures.extend(entry_figure(experiment, model, runs));
    }
    figures
}

fn map_figures(experiment: &Experiment) -> Vec<Figure> {
    let spec = experiment.spec();
    if spec.task != Task::Gridworld {
        return Vec::new();
    }
    let map = &spec.gridworld.map;
    let rows: Vec<String> = map.to_ascii().lines().map(String::from).collect();
    let path = map.shortest_path().unwrap_or_default();
    let mut sets: Vec<&String> = experiment
        .cells()
        .iter()
        .filter_map(|c| c.waypoints.as_ref())
        .collect();
    sets.dedup();
    if sets.is_empty() {
        return vec![Figure {
            file: "map.svg".into(),
            placement: Placement::Figures,
            caption: format!(
                "The grid map: walls, S, G and one of its {} optimal paths ({} moves)",
                map.count_shortest_paths(),
                path.len().saturating_sub(1)
            ),
            chart: Chart::Map {
                title: "The grid map and an optimal path".into(),
                rows,
                path,
                arrows: Vec::new(),
            },
        }];
    }
    sets.into_iter()
        .filter_map(|name| {
            let set = spec.waypoint_sets.get(name)?;
            Some(Figure {
                file: format!("map_{name}.svg"),
                placement: Placement::Figures,
                caption: format!(
                    "The grid map with the `{name}` waypoints (arrows: the advised action) and one of its {} optimal paths ({} moves)",
                    map.count_shortest_paths(),
                    path.len().saturating_sub(1)
                ),
                chart: Chart::Map {
                    title: format!("The grid map, waypoints `{name}`"),
                    rows: rows.clone(),
                    path: path.clone(),
                    arrows: set
                        .waypoints
                        .iter()
                        .map(|w| MapArrow {
                            row: w.row,
                            col: w.col,
                            action: w.action,
                        })
                        .collect(),
                },
            })
        })
        .collect()
}

/// Choices that change what a report shows, never how a number is computed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReportOptions {
    /// Also draw the learning curves and Kaplan–Meier curves of every supervised cell against
    /// its baseline (`--per-cell-figures`).
    pub per_cell_figures: bool,
    /// A draft: this many bootstrap resamples instead of the spec's (`--draft`), said at the
    /// top of the report.
    pub draft_resamples: Option<u32>,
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
        for (m, metric) in analysis.metrics.iter().enumerate().take(2) {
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
        let m = 0;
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
        for &metric in experiment.curve_metrics() {
            figures.push(learning_curve_figure(
                experiment,
                model,
                curves,
                metric,
                &overlaid,
                format!("Learning curves by {}{held}", axis_symbol(axis)),
                format!(
                    "learning_curve_{}_by_{}{suffix}.svg",
                    metric.name(),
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
        short(cell)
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
    metric: CurveMetric,
    cells: &[&Cell],
    title: String,
    file: String,
) -> Figure {
    let task = model.meta.task;
    // curves.csv holds 95% t-intervals whatever the report's confidence level.
    let y_label = format!("{} (mean, 95% band)", metric.label());
    let clip = if task == Task::Gridworld {
        x_clip(model, 0, cells)
    } else {
        f64::INFINITY
    };
    let series = cells
        .iter()
        .map(|c| {
            let mut s = curve_series(curves, c, metric, arm_label(c));
            s.points.retain(|p| p.0 <= clip);
            s
        })
        .collect();
    let steps = metric == CurveMetric::Steps;
    let optimum = match experiment.world() {
        World::Grid { world, .. } => Some(f64::from(world.optimal_length())),
        World::CartPole { .. } => None,
    };
    Figure {
        file,
        placement: Placement::Figures,
        caption: format!("{title}: {y_label}; {}", policy_of(metric, task)),
        chart: Chart::Bands {
            title,
            x_label: "episode".into(),
            y_label,
            series,
            log_y: steps,
            references: optimum
                .filter(|_| steps)
                .map(|l| (l, format!("L* = {l} (the optimal path)")))
                .into_iter()
                .collect(),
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
            undefined_text: format!("> {}", fmt(analysis.horizons[0], 0)),
        },
    })
}

type Trace = Vec<(f64, f64)>;

/// θ (degrees) and x (m) against time after the impulse under `policy`.
fn impulse_trace(
    params: &crate::env::cartpole::CartPoleParams,
    policy: impl Fn(&CartPoleState) -> f64,
) -> (Trace, Trace) {
    let (mut theta, mut x) = (Vec::new(), Vec::new());
    run_recovery(params, policy, |k, s, _| {
        let t = k as f64 * params.dt;
        theta.push((t, wrap_angle(s.theta).to_degrees()));
        x.push((t, s.x));
    });
    (theta, x)
}

/// Paper Fig. 8 over seeds: θ(t) and x(t) after the impulse, median and interquartile band of
/// each cell's learned greedy policies, against the three LQ variants.
fn impulse_figures(model: &ReportModel, impulse: &[ImpulseRow]) -> Vec<Figure> {
    let mut theta: Vec<BandSeries> = Vec::new();
    let mut x: Vec<BandSeries> = Vec::new();
    for cell in &model.cells {
        let rows: Vec<&ImpulseRow> = impulse.iter().filter(|r| r.cell_id == cell.id).collect();
        if rows.is_empty() {
            continue;
        }
        let label = format!("learned, {} (median, IQR)", short(cell));
        theta.push(BandSeries {
            label: label.clone(),
            points: rows
                .iter()
                .map(|r| (r.t, r.theta_median, r.theta_q1, r.theta_q3))
                .collect(),
        });
        x.push(BandSeries {
            label,
            points: rows
                .iter()
                .map(|r| (r.t, r.x_median, r.x_q1, r.x_q3))
                .collect(),
        });
    }
    for r in &model.lq {
        let (th, xx) = (&r.theta, &r.x);
        let line = |t: &[(f64, f64)]| -> Vec<(f64, f64, f64, f64)> {
            t.iter().map(|&(a, b)| (a, b, b, b)).collect()
        };
        theta.push(BandSeries {
            label: r.label.clone(),
            points: line(th),
        });
        x.push(BandSeries {
            label: r.label.clone(),
            points: line(xx),
        });
    }
    let caption = "greedy learned policies alone (no exploration, no supervisor); a run that fell keeps its last state; the LQ controllers alone";
    vec![
        Figure {
            file: "impulse_theta.svg".into(),
            placement: Placement::Figures,
            caption: format!(
                "Response to a 75°/s impulse: pole angle over seeds (paper Fig. 8); {caption}"
            ),
            chart: Chart::Bands {
                title: "Response to a 75°/s impulse: pole angle (Fig. 8)".into(),
                x_label: "time (s)".into(),
                y_label: "θ (degrees)".into(),
                series: theta,
                log_y: false,
                references: vec![(2.0, "±2° band".into()), (-2.0, String::new())],
            },
        },
        Figure {
            file: "impulse_x.svg".into(),
            placement: Placement::Figures,
            caption: format!("Response to a 75°/s impulse: cart position over seeds; {caption}"),
            chart: Chart::Bands {
                title: "Response to a 75°/s impulse: cart position".into(),
                x_label: "time (s)".into(),
                y_label: "x (m)".into(),
                series: x,
                log_y: false,
                references: vec![(2.0, "track end".into()), (-2.0, String::new())],
            },
        },
    ]
}

/// The impulse tolerance toward +θ and −θ of every cell's policies, against the LQ's.
fn tolerance_figure(model: &ReportModel, labels: &[String]) -> Vec<Figure> {
    let analysis = &model.analysis;
    let mut out = Vec::new();
    for measure in [Measure::TolerancePos, Measure::ToleranceNeg] {
        let Some(m) = analysis.measures.iter().position(|&x| x == measure) else {
            continue;
        };
        let cells: Vec<Distribution> = model
            .cells
            .iter()
            .map(|c| Distribution {
                label: labels[c.id].clone(),
                observed: analysis.value_summaries[c.id][m].values.clone(),
                censored: 0,
                supervised: !c.is_baseline(),
            })
            .collect();
        let references = model
            .lq
            .iter()
            .map(|r| {
                let v = match measure {
                    Measure::TolerancePos => r.battery.tolerance_pos,
                    _ => r.battery.tolerance_neg,
                };
                (f64::from(v), r.label.clone())
            })
            .collect();
        let title = format!("{} per cell (greedy policies)", capital(measure.label()));
        out.push(Figure {
            file: format!("distribution_{}.svg", measure.name()),
            placement: Placement::Figures,
            caption: format!("{title}; dashed: the LQ controllers"),
            chart: Chart::Distribution {
                title,
                y_label: "°/s".into(),
                horizon: f64::from(crate::control::battery::TOLERANCE_MAX_DEG),
                cells,
                references,
                censoring: false,
            },
        });
    }
    out
}

fn capital(s: &str) -> String {
    super::text::capitalise(s)
}

/// Paper Fig. 9: the LQ command over the first steps in U after a learned swing-up (the hybrid
/// run of the median-seed policy of the most supervised cell), against ±force.
fn entry_figure(
    experiment: &Experiment,
    model: &ReportModel,
    runs: &[RunRecord],
) -> Option<Figure> {
    let World::CartPole { lq, .. } = experiment.world() else {
        return None;
    };
    let cell = experiment
        .cells()
        .iter()
        .filter(|c| !c.is_baseline())
        .max_by(|a, b| {
            a.supervisor_fraction
                .total_cmp(&b.supervisor_fraction)
                .then(b.id.cmp(&a.id))
        })
        .or_else(|| experiment.cells().first())?;
    let mut mine: Vec<&RunRecord> = runs
        .iter()
        .filter(|r| {
            r.cell_id == cell.id && r.cartpole.is_some_and(|c| c.entry_lq_command.is_some())
        })
        .collect();
    mine.sort_by(|a, b| {
        let v = |r: &RunRecord| r.cartpole.and_then(|c| c.entry_lq_command).unwrap_or(0.0);
        v(a).total_cmp(&v(b)).then(a.replicate.cmp(&b.replicate))
    });
    let run = mine.get(mine.len() / 2)?;
    let training = experiment.cartpole_training(cell)?;
    let q = experiment.replay(cell, run.replicate, |_| {}).policy?;
    let params = experiment.spec().cartpole.params;
    let commands = entry_commands(&params, |s| training.greedy_force(&q, s), lq, 50)?;
    let dt = params.dt;
    let series = vec![(
        format!(
            "LQ command after a learned swing-up (cell {}, replicate {}, the median run)",
            cell.id, run.replicate
        ),
        commands
            .iter()
            .enumerate()
            .map(|(k, &u)| (k as f64 * dt, u))
            .collect(),
    )];
    let f = model.meta.force;
    Some(Figure {
        file: "entry_command.svg".into(),
        placement: Placement::Figures,
        caption: format!(
            "The LQ command at entry into U after a learned swing-up (paper Fig. 9): hybrid policy, the learned greedy policy outside U and the unclamped LQ inside; dashed: the ±{f} N the learner may use"
        ),
        chart: Chart::Lines {
            title: "LQ command at entry into U after a learned swing-up (Fig. 9)".into(),
            x_label: "time since entry into U (s)".into(),
            y_label: "force (N)".into(),
            series,
            reference_lines: vec![(f, format!("±{f} N")), (-f, String::new())],
            legend: LegendPlace::UpperRight,
        },
    })
}
