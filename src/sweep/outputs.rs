//! The sweep's tables: `runs.csv`, `curves.csv` and the long-format per-run curves. Everything
//! is written in run order from sorted records, so the bytes never depend on thread count,
//! shards or resumes.

use crate::error::Result;
use crate::format::{csv_bytes, num, opt};
use crate::named::Named;
use crate::spec::Axis;
use crate::stats::{quantile, t_interval};

use super::cell::Cell;
use super::experiment::Experiment;
use super::ledger::LedgerEntry;

/// The swept values of a cell as CSV fields, in [`Axis`] order.
pub fn cell_fields(cell: &Cell) -> Vec<String> {
    Axis::ALL.iter().map(|&a| cell.value_text(a)).collect()
}

/// The [`Axis`] column names.
pub fn axis_columns() -> impl Iterator<Item = &'static str> {
    Axis::ALL.iter().map(|a| a.name())
}

/// The columns of `runs.csv` for grid-world and cart-pole sweeps.
const RUN_COLUMNS: [&str; 7] = [
    "replicate",
    "seed",
    "episodes",
    "converged",
    "e_conv",
    "e_find",
    "total_steps",
];
const CARTPOLE_COLUMNS: [&str; 5] = [
    "recovery_2deg",
    "recovery_5deg",
    "perturbation_failed",
    "final_steps_upright",
    "final_longest_upright",
];

/// The bytes of `runs.csv` for `entries` (any order; written sorted by run id).
pub fn runs_csv(experiment: &Experiment, entries: &[&LedgerEntry]) -> Result<Vec<u8>> {
    let cartpole = experiment.spec().task.cartpole().is_some();
    let mut header: Vec<&str> = vec!["run_id", "cell_id", "task"];
    header.extend(axis_columns());
    header.extend(RUN_COLUMNS);
    if cartpole {
        header.extend(CARTPOLE_COLUMNS);
    }
    let mut sorted: Vec<&LedgerEntry> = entries.to_vec();
    sorted.sort_by_key(|e| e.record.run_id);
    let task = experiment.spec().task.name();
    let rows = sorted.into_iter().map(|e| {
        let r = &e.record;
        let mut row = vec![
            r.run_id.to_string(),
            r.cell_id.to_string(),
            task.to_string(),
        ];
        row.extend(cell_fields(&experiment.cells()[r.cell_id]));
        row.extend([
            r.replicate.to_string(),
            r.seed.to_string(),
            r.episodes.to_string(),
            u8::from(r.e_conv.is_some()).to_string(),
            opt(r.e_conv),
            opt(r.e_find),
            r.total_steps.to_string(),
        ]);
        if let Some(c) = &r.cartpole {
            row.extend([
                opt(c.recovery_2deg),
                opt(c.recovery_5deg),
                u8::from(c.perturbation_failed).to_string(),
                c.final_steps_upright.to_string(),
                c.final_longest_upright.to_string(),
            ]);
        }
        row
    });
    csv_bytes(&header, rows)
}

/// The bytes of `curves.csv`: per cell, metric and episode block, the distribution over runs of
/// the runs' block means (n, mean with its 95% t-interval, median and quartiles, type 7).
pub fn curves_csv(experiment: &Experiment, entries: &[&LedgerEntry]) -> Result<Vec<u8>> {
    let layout = experiment.curve_layout();
    let metrics = experiment.curve_metrics();
    let mut by_cell: Vec<Vec<&LedgerEntry>> = vec![Vec::new(); experiment.cells().len()];
    for e in entries {
        by_cell[e.record.cell_id].push(e);
    }
    let mut header: Vec<&str> = vec!["cell_id"];
    header.extend(axis_columns());
    header.extend([
        "metric",
        "block",
        "episode_first",
        "episode_last",
        "n",
        "mean",
        "mean_lo",
        "mean_hi",
        "median",
        "q1",
        "q3",
    ]);
    let mut rows = Vec::new();
    for (cell, runs) in experiment.cells().iter().zip(by_cell.iter_mut()) {
        runs.sort_by_key(|e| e.record.run_id);
        for (m, metric) in metrics.iter().enumerate() {
            for b in 0..layout.blocks {
                let mut values: Vec<f64> = runs
                    .iter()
                    .filter_map(|e| e.curves.get(m).and_then(|c| c.get(b as usize)).copied())
                    .collect();
                if values.is_empty() {
                    continue;
                }
                let est = t_interval(&values, 0.95);
                values.sort_by(f64::total_cmp);
                let (first, last) = layout.episodes_of(b);
                let mut row = vec![cell.id.to_string()];
                row.extend(cell_fields(cell));
                row.extend([
                    metric.name().to_string(),
                    b.to_string(),
                    first.to_string(),
                    last.to_string(),
                    values.len().to_string(),
                    num(est.point_estimate),
                    num(est.confidence_interval.lower_bound),
                    num(est.confidence_interval.upper_bound),
                    num(quantile(&values, 0.5)),
                    num(quantile(&values, 0.25)),
                    num(quantile(&values, 0.75)),
                ]);
                rows.push(row);
            }
        }
    }
    csv_bytes(&header, rows)
}

/// The bytes of `curves_runs.csv` (`--save-curves`): every run's block means in long format.
pub fn curves_runs_csv(experiment: &Experiment, entries: &[&LedgerEntry]) -> Result<Vec<u8>> {
    let layout = experiment.curve_layout();
    let metrics = experiment.curve_metrics();
    let mut sorted: Vec<&LedgerEntry> = entries.to_vec();
    sorted.sort_by_key(|e| e.record.run_id);
    let header = [
        "run_id",
        "cell_id",
        "replicate",
        "metric",
        "block",
        "episode_first",
        "episode_last",
        "value",
    ];
    let mut rows = Vec::new();
    for e in sorted {
        for (m, metric) in metrics.iter().enumerate() {
            for (b, v) in e.curves.get(m).into_iter().flatten().enumerate() {
                let (first, last) = layout.episodes_of(b as u32);
                rows.push(vec![
                    e.record.run_id.to_string(),
                    e.record.cell_id.to_string(),
                    e.record.replicate.to_string(),
                    metric.name().to_string(),
                    b.to_string(),
                    first.to_string(),
                    last.to_string(),
                    num(*v),
                ]);
            }
        }
    }
    csv_bytes(&header, rows)
}
