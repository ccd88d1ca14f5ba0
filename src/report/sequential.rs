//! Sequential replication: the spec's `replicates` are a pilot; then, in seeded batches, every
//! comparison whose interval of the RMST difference on the chosen metric is wider than the
//! target gets n = ⌈n·(h/target)²⌉ replicates per cell (at least 20% more than it has, at most
//! `max_replicates`), until every comparison reaches the target or the cap.
//!
//! The stopping rule looks at the interval's width only, never at where it lies, which is why
//! the final interval keeps its coverage (measured by the coverage harness: docs/coverage.md).
//! Each batch's plan is a function of the runs of the batches before it and of the bootstrap
//! seed: the same seeds give the same batches and the same bytes, whatever `--jobs`, and
//! `srl-sweep report` replays the batches to check runs.csv.

use crate::spec::Sequential;
use crate::stats::bootstrap::BootstrapConfig;
use crate::sweep::run::{Planner, Stage};
use crate::sweep::{Experiment, Plan, RunRecord};

use super::analysis::{baseline_of, cell_observations, compare};
use super::metric::Metric;

/// The smallest growth of a batch: a comparison short of its target grows by at least this
/// factor, so a sweep takes few batches.
pub const MIN_GROWTH: f64 = 1.2;

/// The replicates per cell a comparison with `n` per cell and an interval half-width `h` asks
/// for in the next batch: ⌈n·(h/target)²⌉, at least 20% more than n, at most `max`; `None`
/// when it has reached the target (or the cap). An undefined half-width asks for the cap.
pub fn next_size(n: u32, h: f64, target: f64, max: u32) -> Option<u32> {
    if h <= target || n >= max {
        return None;
    }
    let wanted = if h.is_finite() {
        (f64::from(n) * (h / target).powi(2)).ceil()
    } else {
        f64::INFINITY
    };
    Some(
        wanted
            .max((f64::from(n) * MIN_GROWTH).ceil())
            .min(f64::from(max)) as u32,
    )
}

/// One comparison's course through the batches.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedComparison {
    /// The supervised cell.
    pub cell_id: usize,
    /// Its baseline.
    pub baseline_id: usize,
    /// The pilot's half-width of the Δ RMST interval (NaN where it was undefined).
    pub pilot_halfwidth: f64,
    /// The half-width at the last batch.
    pub final_halfwidth: f64,
    /// Whether the cap stopped it short of the target.
    pub capped: bool,
}

/// Where a sequential sweep stands.
#[derive(Debug, Clone, PartialEq)]
pub struct SequentialPlan {
    /// The settings.
    pub settings: Sequential,
    /// The metric.
    pub metric: Metric,
    /// The pilot's replicates per cell.
    pub pilot: u32,
    /// The runs to have: the last batch's plan.
    pub plan: Plan,
    /// Batches planned so far (the pilot is batch 1).
    pub batches: u32,
    /// Whether every run of `plan` is present and no comparison asks for more: the sweep is
    /// done.
    pub complete: bool,
    /// Per comparison, in cell order (as of the last batch whose runs are all present).
    pub comparisons: Vec<PlannedComparison>,
}

/// The engine's planner of sequential stages ([`crate::sweep::run()`]): each stage's runs plan
/// the next, with the spec's bootstrap settings.
#[derive(Debug, Clone, Copy, Default)]
pub struct SequentialPlanner;

impl Planner for SequentialPlanner {
    fn next(&self, experiment: &Experiment, records: &[RunRecord]) -> Option<Stage> {
        let cfg = super::analysis::bootstrap_config(experiment.spec());
        plan(experiment, records, &cfg).map(|p| Stage {
            plan: p.plan,
            batches: p.batches,
            complete: p.complete,
        })
    }
}

/// Replays the batches of `experiment`'s sequential replication over `runs`: from the pilot,
/// each batch whose runs are all present plans the next. `None` when the spec is not
/// sequential.
pub fn plan(
    experiment: &Experiment,
    runs: &[RunRecord],
    cfg: &BootstrapConfig,
) -> Option<SequentialPlan> {
    let spec = experiment.spec();
    let settings = spec.sequential.clone()?;
    let metric = Metric::named(experiment, &settings.metric).expect("validated metric name");
    let horizon = metric.horizon(experiment);
    let cells = experiment.cells();
    let max = settings.max_replicates;
    let mut plan = experiment.base_plan();
    let mut batches = 1;
    let mut comparisons: Vec<PlannedComparison> = Vec::new();
    loop {
        let within: Vec<RunRecord> = runs
            .iter()
            .filter(|r| r.replicate < plan.replicates(r.cell_id))
            .cloned()
            .collect();
        if (within.len() as u64) < plan.total() {
            return Some(SequentialPlan {
                settings,
                metric,
                pilot: spec.replicates,
                plan,
                batches,
                complete: false,
                comparisons,
            });
        }
        let mut next: Vec<u32> = plan.per_cell().to_vec();
        let mut now = Vec::new();
        for cell in cells.iter().filter(|c| !c.is_baseline()) {
            let Some(baseline) = baseline_of(cells, cell) else {
                continue;
            };
            let sup = cell_observations(&within, cell.id, metric, horizon);
            let base = cell_observations(&within, baseline, metric, horizon);
            let c = compare(
                (cell.id, baseline),
                &sup,
                &base,
                (metric, horizon),
                cfg,
                None,
            );
            let h = (c.delta_rmst.hi - c.delta_rmst.lo) / 2.0;
            let n = plan.replicates(cell.id).max(plan.replicates(baseline));
            // Short of the target, or undefined (NaN): not reached.
            let short = h.is_nan() || h > settings.delta_rmst;
            if let Some(grown) = next_size(n, h, settings.delta_rmst, max) {
                next[cell.id] = next[cell.id].max(grown);
                next[baseline] = next[baseline].max(grown);
            }
            let pilot_halfwidth = comparisons
                .iter()
                .find(|p| p.cell_id == cell.id)
                .map_or(h, |p| p.pilot_halfwidth);
            now.push(PlannedComparison {
                cell_id: cell.id,
                baseline_id: baseline,
                pilot_halfwidth,
                final_halfwidth: h,
                capped: short && n >= max,
            });
        }
        comparisons = now;
        let next = Plan::from_counts(next);
        if next == plan {
            return Some(SequentialPlan {
                settings,
                metric,
                pilot: spec.replicates,
                plan,
                batches,
                complete: true,
                comparisons,
            });
        }
        plan = next;
        batches += 1;
    }
}
